"""CPL's parts without SAPIEN: sample selection, the buffer after a crash, statistics, the base checkpoint."""

from __future__ import annotations

import json
from dataclasses import dataclass, replace

import numpy as np
import pytest
import torch

from lerobot_scvla.cpl.buffer import SampleBuffer
from lerobot_scvla.cpl.checkpoints import (
    checkpoint_ema,
    normalizer_stats,
    prepare_base_checkpoint,
    same_stats,
    write_dataset_stats,
)
from lerobot_scvla.cpl.configuration_cpl import CPLConfig, CPLPolicyConfig
from lerobot_scvla.cpl.rollouts import rollout_figures
from lerobot_scvla.cpl.samples import CorrectedSample, select_corrected
from lerobot_scvla.dataset_io import shard_name
from lerobot_scvla.rollout_log import EnvAttemptRecord, PolicyAttemptRecord, append_record

POSE = [0.1, 0.2, 5.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0]


def _env(cat: str, i: int, a: int, ok: bool, stopped: bool = False) -> EnvAttemptRecord:
    cause = "none" if ok else "position"
    pose = [v + a for v in POSE]
    return EnvAttemptRecord(i, a, cat, "test", 0, pose, ok, cause, 0.0, stopped, "open the lid")


def test_only_successful_slow_corrections_become_samples():
    records = [
        _env("Box", 0, 0, False), _env("Box", 0, 1, True),  # corrected: a sample
        _env("Box", 1, 0, True),  # the fast system succeeded: nothing to learn
        _env("Door", 0, 0, False), _env("Door", 0, 1, False), _env("Door", 0, 2, True),  # corrected on try 2
        _env("Door", 1, 0, False), _env("Door", 1, 1, False, stopped=True),  # stopped
        _env("Safe", 0, 0, False), _env("Safe", 0, 1, True),  # a resampled fast pose, not a correction
        _env("Box", 0, 0, False), _env("Box", 0, 1, True),  # the same scene logged again: no duplicate
    ]  # fmt: skip
    policy = [
        PolicyAttemptRecord(0, 1, "slow", category="Box"),
        PolicyAttemptRecord(0, 1, "slow", category="Door"),
        PolicyAttemptRecord(0, 2, "slow", category="Door"),
        PolicyAttemptRecord(0, 1, "fast_resample", category="Safe"),
    ]
    samples = select_corrected(records + policy, round_index=3)
    assert [(s.category, s.scene_index, s.attempt) for s in samples] == [("Box", 0, 1), ("Door", 0, 2)]
    assert samples[0].pose == tuple(v + 1 for v in POSE) and samples[0].round == 3
    assert samples[0].sample_id == "r0003/Box/test/0/0/a1"
    assert CorrectedSample.from_dict(json.loads(json.dumps(samples[1].to_dict()))) == samples[1]
    # Without the policy's half, any success after the first attempt counts.
    loose = select_corrected(records, round_index=1, require_policy=False)
    assert {(s.category, s.attempt) for s in loose} == {("Box", 1), ("Door", 2), ("Safe", 1)}


def test_rollout_figures_count_fast_and_fast_slow_episodes(tmp_path):
    log = tmp_path / "env.jsonl"
    for rec in (_env("Box", 0, 0, False), _env("Box", 0, 1, True), _env("Box", 1, 0, True),
                _env("Kettle", 0, 0, False), _env("Kettle", 0, 1, False)):  # fmt: skip
        append_record(log, rec)
    fig = rollout_figures(log)
    assert fig["episodes"] == 3
    assert fig["fast"] == {"success": round(1 / 3, 4), "seen": 0.5, "unseen": 0.0}
    assert fig["fast_slow"] == {"success": round(2 / 3, 4), "seen": 1.0, "unseen": 0.0}


# --------------------------------------------------------------------------------------------- buffer
@dataclass
class _Obs:
    rgb: np.ndarray
    depth: np.ndarray
    intrinsics: np.ndarray
    extrinsics: np.ndarray


@dataclass
class _Result:
    success: bool
    displacement: float
    end_state: _Obs


class _FakeWorld:
    """Stands in for the SAPIEN world: a scene's image is a function of its key; poses with x < 0 fail."""

    size = 16

    def load(self, key, assets="procedural"):
        self.key = key
        return type("Spec", (), {"task": f"open the {key.category}"})()

    def render(self) -> _Obs:
        rng = np.random.default_rng(self.key.index)
        return _Obs(rng.integers(0, 255, (self.size, self.size, 3), dtype=np.uint8),
                    np.ones((self.size, self.size, 1), np.float32), np.eye(3), np.zeros((3, 4)))  # fmt: skip

    def execute(self, pose, render_end_state=False) -> _Result:
        return _Result(bool(pose[0] >= 0), 0.2, self.render())

    def restore(self) -> None:
        pass


def _samples(round_index: int, n: int, bad: int = -1) -> list[CorrectedSample]:
    return [
        CorrectedSample(
            round_index, "Box", "test", 0, i, 1, tuple([-1.0 if i == bad else 0.1 * i, *POSE[1:]]), ""
        )
        for i in range(n)
    ]


def test_buffer_after_a_crash_keeps_whole_rounds_and_no_duplicates(tmp_path):
    world = _FakeWorld()
    buf = SampleBuffer(tmp_path / "buffer", image_size=16, params={"run": 1})
    buf.add_round(1, _samples(1, 3, bad=2), world)  # the third pose does not open the part again: dropped
    assert buf.count() == 2 and buf.manifest.shards[1].stats == {"corrected": 3, "kept": 2, "unverified": 1}
    # A kill while round 2 was written: a half shard in tmp/ and one renamed but not yet in the manifest.
    (tmp_path / "buffer" / "tmp" / f"{shard_name(2)}.123").mkdir(parents=True)
    stray = tmp_path / "buffer" / "shards" / shard_name(3)
    stray.mkdir()
    reopened = SampleBuffer(tmp_path / "buffer", image_size=16, params={"run": 1})
    assert reopened.rounds() == [1] and not stray.exists()
    assert not (tmp_path / "buffer" / "tmp").exists()
    reopened.add_round(2, _samples(2, 2), world)
    reopened.add_round(2, _samples(2, 2), world)  # a rerun of a finished round writes nothing again
    ids = [s.sample_id for s in reopened.samples()]
    assert len(ids) == len(set(ids)) == 4
    assert reopened.manifest.shards[2].samples == (2, 4)
    from lerobot.datasets import LeRobotDataset

    ds = LeRobotDataset("x", root=reopened.manifest.shard_dir(2) / "data")
    assert len(ds) == 2 and float(ds[1]["action"][0]) == pytest.approx(0.1)
    with pytest.raises(FileExistsError):
        SampleBuffer(tmp_path / "buffer", image_size=16, params={"run": 2})


def test_training_set_keeps_the_given_statistics(tmp_path):
    world = _FakeWorld()
    buf = SampleBuffer(tmp_path / "buffer", image_size=16)
    buf.add_round(1, _samples(1, 3), world)
    buf.add_round(2, _samples(2, 2), world)
    own = json.loads((buf.manifest.shard_dir(1) / "data" / "meta" / "stats.json").read_text())
    action = {"min": [-5.0] * 9, "max": [5.0] * 9, "mean": [0.0] * 9, "std": [1.0] * 9, "count": [9]}
    base = {"action": action, "not.a.feature": {"min": [0.0]}}
    out = buf.build_training_set(tmp_path / "train", [1, 2], base)
    stats = json.loads((out / "meta" / "stats.json").read_text())
    assert stats["action"] == base["action"] and "not.a.feature" not in stats
    assert own["action"]["max"] != base["action"]["max"]  # what lerobot-train would have used instead
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["total_episodes"] == 5
    assert write_dataset_stats(out, base) == ["action"]


def test_training_set_mixes_in_the_asked_fraction_of_replay_frames(tmp_path):
    """``--replay_fraction``: frames of the original training data join the buffer's, drawn with the seed."""
    from lerobot.datasets import LeRobotDataset

    world = _FakeWorld()
    original = SampleBuffer(tmp_path / "original", image_size=16)
    shifted = [replace(s, pose=(0.5 + 0.01 * i, *POSE[1:])) for i, s in enumerate(_samples(1, 4))]
    original.add_round(1, shifted, world)
    source = original.manifest.shard_dir(1) / "data"
    buf = SampleBuffer(tmp_path / "buffer", image_size=16)
    buf.add_round(1, _samples(1, 3), world)
    action = {"min": [-5.0] * 9, "max": [5.0] * 9, "mean": [0.0] * 9, "std": [1.0] * 9, "count": [9]}
    out = buf.build_training_set(
        tmp_path / "train", [1], {"action": action}, replay=source, replay_fraction=0.5
    )
    ds = LeRobotDataset("x", root=out)
    firsts = sorted(round(float(ds[i]["action"][0]), 4) for i in range(len(ds)))
    assert len(ds) == 6  # 3 buffer samples + 3 replayed: half of the merged set
    assert firsts[:3] == [0.0, 0.1, 0.2] and all(0.5 <= x <= 0.53 for x in firsts[3:])
    assert not (tmp_path / "train.replay").exists()
    again = buf.build_training_set(
        tmp_path / "again", [1], {"action": action}, replay=source, replay_fraction=0.5
    )
    ds2 = LeRobotDataset("y", root=again)
    assert sorted(round(float(ds2[i]["action"][0]), 4) for i in range(len(ds2))) == firsts  # the same draw


# ------------------------------------------------------------------------------------- checkpoints
def test_round_zero_checkpoint_starts_the_ema_at_the_base(tmp_path):
    from lerobot.datasets import LeRobotDataset

    from lerobot_scvla.policy.modeling_scvla import SCVLAPolicy
    from lerobot_scvla.testing import build_synthetic_dataset
    from tests.policy.conftest import make_small_policy

    root = tmp_path / "ds"
    build_synthetic_dataset(root, "local/cpl_unit", image_size=32, num_success=4, num_failure=1)
    ds = LeRobotDataset("local/cpl_unit", root=root, depth_output_unit="m")
    policy, pre, post = make_small_policy(ds, image_size=32, tiny={"vision_pretrained": False},
                                          adapters={"ema_decay": 0.5})  # fmt: skip
    # A base with an EMA: inference used the shadow, so the CPL base must start from it.
    policy.update()
    with torch.no_grad():
        for p in policy.get_optim_params():
            p.add_(0.25)
    with policy.inference_weights():
        shadow = {n: p.detach().clone() for n, p in policy.named_parameters()}
    base = tmp_path / "base"
    policy.save_pretrained(base)
    pre.save_pretrained(base)
    post.save_pretrained(base)

    ckpt = prepare_base_checkpoint(base, tmp_path / "round_000", use_ema=True, ema_decay=0.999)
    loaded = SCVLAPolicy.from_pretrained(ckpt)
    assert loaded.config.adapters.finetune_mode == "adapters" and loaded.config.adapters.ema_decay == 0.999
    trainable = {n for n, p in loaded.named_parameters() if p.requires_grad}
    assert trainable and all("lora_" in n for n in trainable)
    for n, p in loaded.named_parameters():
        torch.testing.assert_close(p.detach(), shadow[n])  # the base's inference weights are the live ones
    for name, _ in loaded.ema._targets:
        torch.testing.assert_close(getattr(loaded.ema, name.replace(".", "__")), shadow[name])
    assert checkpoint_ema(ckpt) == {"decay": 0.999, "initialized": True, "num_updates": 0}
    assert same_stats(normalizer_stats(ckpt), normalizer_stats(base), "action")
    plain = prepare_base_checkpoint(base, tmp_path / "plain", use_ema=False, ema_decay=0.999)
    assert checkpoint_ema(plain)["decay"] == 0.0 and SCVLAPolicy.from_pretrained(plain).ema is None


def test_config_checks_and_resume_params():
    with pytest.raises(ValueError, match="method"):
        CPLConfig(method="synaptic_intelligence")
    cfg = CPLConfig(method="replay")
    assert cfg.effective_replay_fraction == 0.5 and not cfg.use_ema
    with pytest.raises(ValueError, match="replay_dataset"):
        CPLConfig(method="replay", output_dir="x", policy=CPLPolicyConfig(path="y")).validate_paths()
    a, b = CPLConfig(rounds=2).run_params(), CPLConfig(rounds=6, overwrite=True, plot="p.png").run_params()
    assert a == b and "rounds" not in a and "plot" not in a


def test_per_update_ema_blends_what_the_fine_tune_changed(tmp_path):
    from safetensors.torch import load_file, save_file

    from lerobot_scvla.cpl.checkpoints import blend_checkpoint

    before, after = tmp_path / "before", tmp_path / "after"
    before.mkdir()
    after.mkdir()
    frozen = torch.arange(6, dtype=torch.float32).reshape(2, 3)
    save_file(
        {"lora.a": torch.zeros(4), "frozen": frozen, "steps": torch.tensor([3])},
        str(before / "model.safetensors"),
    )
    save_file(
        {"lora.a": torch.full((4,), 2.0), "frozen": frozen.clone(), "steps": torch.tensor([9])},
        str(after / "model.safetensors"),
    )
    assert blend_checkpoint(before, after, 0.75) == 1
    out = load_file(str(after / "model.safetensors"))
    torch.testing.assert_close(out["lora.a"], torch.full((4,), 0.5))  # 0.75 * 0 + 0.25 * 2
    torch.testing.assert_close(out["frozen"], frozen)
    assert int(out["steps"]) == 9
    save_file({"other": torch.zeros(1)}, str(before / "model.safetensors"))
    with pytest.raises(ValueError, match="not the same model"):
        blend_checkpoint(before, after, 0.5)


def test_ema_granularity_flags():
    step = CPLConfig()
    assert step.use_ema and step.update_blend is None
    update = CPLConfig(ema_granularity="update")
    assert not update.use_ema and update.update_blend == pytest.approx(0.999**100)
    assert CPLConfig(ema_granularity="update", ema_update_decay=0.8).update_blend == 0.8
    assert CPLConfig(method="finetune", ema_granularity="update").update_blend is None
    with pytest.raises(ValueError, match="ema_granularity"):
        CPLConfig(ema_granularity="epoch")
