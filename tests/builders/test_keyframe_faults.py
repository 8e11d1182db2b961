"""``scvla-build-keyframe-faults``: every keyframe clean and with each fault, labelled by the simulator.

The slow tests build two seeds of ``take_usb_out`` with the position and gripper faults at 64 px (killed
after the first shard, then resumed), and check every frame against the demonstrator and against an
independent physics-only run of the same fault (:func:`run_with_fault`).
"""

from __future__ import annotations

import json
import subprocess

import draccus
import numpy as np
import pytest

from dataset_builders.keyframe_faults.config import BuildKeyframeFaultsConfig
from dataset_builders.keyframe_faults.record import FAULT_CAUSES, failure_id, fault_rng
from lerobot_scvla import keys
from lerobot_scvla.schema import FailureCause
from lerobot_scvla.sim.keyframe_tasks.faults import ROTATION_OFFSET, KeyframeFault
from lerobot_scvla.sim.keyframe_tasks.tasks import TASK_NAMES
from tests.builders.conftest import build_killed_after_one_shard
from tests.conftest import venv_command

SIZE = 64
REPO = "local/kf_faults_test"


def _cfg(root, **kw) -> BuildKeyframeFaultsConfig:
    args = {"task": "take_usb_out", "episodes_per_task": 2, "episodes_per_shard": 1, "image_size": SIZE,
            "faults": "gripper,position", "root": str(root), "repo_id": REPO}  # fmt: skip
    return BuildKeyframeFaultsConfig(**{**args, **kw})


def test_config_orders_the_faults_and_names_the_bad_flag():
    cfg = BuildKeyframeFaultsConfig(faults="gripper,position", draws=2)
    assert cfg.fault_kinds == [KeyframeFault.POSITION, KeyframeFault.GRIPPER]
    assert {"faults", "draws", "tasks"} <= set(cfg.generation_params())
    with pytest.raises(ValueError, match="wobble"):
        BuildKeyframeFaultsConfig(faults="position,wobble")
    with pytest.raises(ValueError, match="draws"):
        BuildKeyframeFaultsConfig(draws=0)
    with pytest.raises(ValueError, match="open_drawer"):
        BuildKeyframeFaultsConfig(task="open_drawer")


def test_fault_ranges_parse_from_the_command_line_and_are_part_of_the_dataset():
    cfg = draccus.parse(BuildKeyframeFaultsConfig, args=["--position_offset=[0.02,0.15]"])
    assert cfg.fault_sizes.position == (0.02, 0.15) and cfg.fault_sizes.rotation == ROTATION_OFFSET
    assert (
        cfg.generation_params()["position_offset"]
        != BuildKeyframeFaultsConfig().generation_params()["position_offset"]
    )
    with pytest.raises(ValueError, match="--position_offset"):
        BuildKeyframeFaultsConfig(position_offset=(0.15, 0.02))


def test_the_cli_rejects_a_bad_fault_in_one_line():
    proc = subprocess.run([venv_command("scvla-build-keyframe-faults"), "--faults=wobble"],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert proc.returncode == 2
    assert "wobble" in proc.stderr and "Traceback" not in proc.stderr


def test_failure_ids_are_unique_over_tasks_seeds_keyframes_faults_and_draws():
    ids = {
        failure_id(task, seed, k, fault, draw)
        for task in TASK_NAMES
        for seed in (0, 1, 999_999, 1_000_000, 2**24 - 1)
        for k in range(16)
        for fault in KeyframeFault
        for draw in range(10)
    }
    assert len(ids) == len(TASK_NAMES) * 5 * 16 * len(KeyframeFault) * 10
    assert min(ids) >= 0 and max(ids) < 2**63


@pytest.fixture(scope="module")
def fault_dataset(tmp_path_factory, render_device):
    """A finished 2-seed build, made by resuming a build killed after its first shard."""
    import dataset_builders.keyframe_faults.build as build

    root = tmp_path_factory.mktemp("kff") / "faults"
    run = build_killed_after_one_shard(build, "build_keyframe_faults", _cfg(root))
    assert run.shards_after_kill == ["take_usb_out-000000"]
    assert run.root == root
    assert run.resumed == [("take_usb_out", 1)]  # the finished shard is kept
    return root


@pytest.mark.slow
@pytest.mark.render
def test_frames_hold_the_demonstrator_the_fault_and_the_simulators_verdict(fault_dataset):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_scvla.sim.keyframe_tasks.codec import encode_keyframe
    from lerobot_scvla.sim.keyframe_tasks.faults import run_with_fault
    from lerobot_scvla.sim.keyframe_tasks.keyframe_world import KeyframeWorld, demonstrator_keyframes

    ds = LeRobotDataset(REPO, root=fault_dataset)
    record = json.loads((fault_dataset / "meta" / "scvla_build.json").read_text())
    row = record["per_task"]["take_usb_out"]
    assert row["kept"] == 2 and ds.meta.total_episodes == len(ds) == row["frames"]
    assert row["clean"] == 8 and row["faulty"] == 16  # 4 keyframes before success x (1 clean + 2 faults)
    physics = KeyframeWorld(render=False)
    lost_ids = []
    for i in range(len(ds)):
        f = ds[i]
        seed, k = int(f["keyframe.task_seed"]), int(f[keys.OBS_KEYFRAME_INDEX])
        fault_code = int(f["keyframe.fault"])
        ext = f[keys.EXTRINSICS].numpy().reshape(3, 4)
        demo = encode_keyframe(demonstrator_keyframes("take_usb_out", seed)[k], "camera", ext)
        action, executed = f[keys.ACTION].numpy(), f["keyframe.executed"].numpy()
        np.testing.assert_allclose(action, demo, atol=1e-5)  # the answer is always the demonstrator's
        assert f["task"] == "take the usb stick out of the computer"
        rest = int(f["keyframe.rest_succeeds"])
        # the slow system's label, in the schema's columns: done = the task still finishes uncorrected
        np.testing.assert_allclose(f[keys.ATTEMPT_POSE].numpy(), executed[:9], atol=1e-6)
        assert float(f[keys.ATTEMPT_GRIPPER]) == executed[9]  # the gripper command the prompts quote
        assert int(f[keys.ATTEMPT_SUCCESS]) == rest
        assert int(f[keys.ATTEMPT_CAUSE]) == (FailureCause.NONE if rest else fault_code)
        if fault_code == FailureCause.NONE:
            np.testing.assert_allclose(executed, action, atol=1e-6)
            assert rest == 1 and int(f["keyframe.subgoal_reached"]) == 1 and int(f[keys.FAILURE_ID]) == -1
            continue
        fault = next(kf for kf, cause in FAULT_CAUSES.items() if cause == fault_code)
        if fault is KeyframeFault.POSITION:
            assert 0.02 - 1e-4 <= np.linalg.norm(executed[:3] - action[:3]) <= 0.05 + 1e-4
            np.testing.assert_allclose(executed[3:], action[3:], atol=1e-5)
        else:
            np.testing.assert_allclose(executed[:9], action[:9], atol=1e-6)
            assert executed[9] == 1.0 - action[9]
        sample = run_with_fault(physics, "take_usb_out", seed, k, fault,
                                fault_rng("take_usb_out", seed, k, fault, 0), continue_demo=True)  # fmt: skip
        assert int(f["keyframe.subgoal_reached"]) == int(sample.check.reached)
        assert rest == int(sample.rest_succeeds)
        retry, backup = int(f["keyframe.retry_succeeds"]), int(f["keyframe.backup_succeeds"])
        if rest:
            assert int(f[keys.FAILURE_ID]) == -1 and retry == backup == -1
        else:
            lost_ids.append(int(f[keys.FAILURE_ID]))
            assert retry in (0, 1) and backup in ((0, 1) if k > 0 else (-1,))
        if k == 2 and fault is KeyframeFault.GRIPPER:  # a missed grasp: lost, and grasping again saves it
            assert rest == 0 and retry == 1
        front, end = f[keys.FRONT], f[keys.END_STATE]
        assert tuple(end.shape) == (3, SIZE, SIZE) and float((front - end).abs().max()) > 0
    assert lost_ids and len(set(lost_ids)) == len(lost_ids) and min(lost_ids) >= 0
    assert record["summary"].startswith("take_usb_out 2/2 seeds: 16 faulty keyframes")


@pytest.mark.slow
@pytest.mark.render
def test_a_rerun_returns_the_finished_build_and_other_flags_need_overwrite(fault_dataset):
    from dataset_builders.keyframe_faults.build import build_keyframe_faults

    before = (fault_dataset / "meta" / "info.json").stat().st_mtime_ns
    assert build_keyframe_faults(_cfg(fault_dataset)) == fault_dataset
    assert (fault_dataset / "meta" / "info.json").stat().st_mtime_ns == before
    with pytest.raises(FileExistsError, match="overwrite"):
        build_keyframe_faults(_cfg(fault_dataset, draws=2))


@pytest.mark.slow
@pytest.mark.render
def test_scvla_trains_on_the_faults_and_checks_every_keyframe_in_lerobot_eval(fault_dataset, tmp_path):
    from lerobot_scvla.policy.slow_system import DETECT_SCORE
    from lerobot_scvla.rollout_log import PolicyAttemptRecord, read_records

    train_dir = tmp_path / "scvla"
    train = [
        venv_command("lerobot-train"), "--policy.type=scvla", "--policy.device=cpu",
        "--policy.push_to_hub=false", f"--policy.image_size={SIZE}", f"--dataset.repo_id={REPO}",
        f"--dataset.root={fault_dataset}",
        "--steps=4", "--batch_size=4", "--num_workers=0", "--save_freq=4", "--log_freq=2",
        "--wandb.enable=false", f"--output_dir={train_dir}",
    ]  # fmt: skip
    proc = subprocess.run(train, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    ckpt = train_dir / "checkpoints" / "last" / "pretrained_model"
    saved = json.loads((ckpt / "config.json").read_text())
    assert saved["output_features"]["action"]["shape"] == [10]
    _check_held_out_corrections(ckpt, fault_dataset)
    log = tmp_path / "rollout.jsonl"
    evaluate = [
        venv_command("lerobot-eval"), f"--policy.path={ckpt}", "--policy.device=cpu",
        "--policy.slow.max_corrections=1", f"--policy.rollout_log={log}", "--env.type=sapien_keyframes",
        "--env.task=take_usb_out", f"--env.image_size={SIZE}", "--eval.n_episodes=1", "--eval.batch_size=1",
        "--eval.use_async_envs=false", "--seed=0", f"--output_dir={tmp_path / 'eval'}",
    ]  # fmt: skip
    proc = subprocess.run(evaluate, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    records = [r for r in read_records(log) if isinstance(r, PolicyAttemptRecord)]
    assert [r.attempt for r in records] == list(range(len(records)))  # one record per keyframe, in order
    assert records[0].system == "fast" and DETECT_SCORE not in records[0].scores
    checked = [r for r in records[1:] if DETECT_SCORE in r.scores]
    assert checked and "from here?" in checked[0].prompts["detect"]  # every later keyframe is checked ...
    assert sum(r.system == "slow" for r in records) <= 1  # ... and at most one is corrected
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    assert info["per_group"]["take_usb_out"]["n_episodes"] == 1
    fte_log = tmp_path / "fast_then_experts.jsonl"  # the same checkpoint as Fast-then-Experts: no detection
    fte = [arg for arg in evaluate if not arg.startswith(("--policy.rollout_log", "--output_dir"))]
    fte += ["--policy.ablations.slow_system=fast_then_experts", "--policy.experts.name=grasp",
            f"--policy.rollout_log={fte_log}", f"--output_dir={tmp_path / 'eval_fte'}"]  # fmt: skip
    proc = subprocess.run(fte, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    records = [r for r in read_records(fte_log) if isinstance(r, PolicyAttemptRecord)]
    assert records and all(r.system in ("fast", "fast_then_experts") for r in records)
    assert not any(DETECT_SCORE in r.scores for r in records)
    assert all(c.expert == "grasp" for r in records for c in r.expert_calls)


def _check_held_out_corrections(ckpt, root):
    """figure_slow_system's held-out figures of a keyframe checkpoint: one correction per lost failure."""
    from lerobot_scvla.video_decoding import open_dataset
    from tests.conftest import load_example

    held = load_example("figure_slow_system").detection_accuracy(ckpt, root, REPO, limit=100_000)
    ds = open_dataset(REPO, root=root)
    failed: dict[str, dict[int, float]] = {}
    for i in range(len(ds)):
        item = ds[i]
        if int(item[keys.FAILURE_ID]) >= 0:
            cause = FailureCause(int(item[keys.ATTEMPT_CAUSE])).word
            gap = np.linalg.norm(item[keys.ATTEMPT_POSE][:3].numpy() - item[keys.ACTION][:3].numpy())
            failed.setdefault(cause, {})[int(item[keys.FAILURE_ID])] = float(gap)
    assert failed and set(held["correction"]) == set(failed)
    for cause, gaps in failed.items():
        row = held["correction"][cause]
        assert row["n"] == len(gaps) == held["cause_n"][cause]
        assert row["failed_cm_median"] == round(100 * float(np.median(list(gaps.values()))), 1)
        assert row["corrected_cm_median"] >= 0 and 0 <= row["closer"] <= 1 and 0 <= row["gripper_right"] <= 1
