"""``scvla-build-keyframe-demos``: the scripted demonstrations as a LeRobotDataset, resumable, and trainable.

The slow tests record 2 demonstrations of two tasks at 64 px in this process (one render world), check the
frames against the demonstrator's keyframes, kill a build after its first shard and resume it, then train
LeRobot's ACT on the dataset for a few steps with ``lerobot-train`` and run it with ``lerobot-eval`` on the
``sapien_keyframes`` env: the chain demonstrations -> dataset -> policy -> closed-loop eval.
"""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

from dataset_builders.keyframe_demos.config import BuildKeyframeDemosConfig
from lerobot_scvla import keys
from tests.builders.conftest import build_killed_after_one_shard
from tests.conftest import venv_command

TASKS = "close_box,take_usb_out"
SIZE = 64


def _cfg(root, **kw) -> BuildKeyframeDemosConfig:
    args = {"task": TASKS, "episodes_per_task": 2, "episodes_per_shard": 1, "image_size": SIZE,
            "root": str(root), "repo_id": "local/kf_demos_test"}  # fmt: skip
    return BuildKeyframeDemosConfig(**{**args, **kw})


def test_config_selects_tasks_in_order_and_names_the_bad_one():
    cfg = BuildKeyframeDemosConfig(task="take_usb_out,close_box", episodes_per_task=3, episodes_per_shard=2)
    assert cfg.tasks == ["close_box", "take_usb_out"]
    assert cfg.shards() == [("close_box", 0, 2), ("close_box", 2, 1), ("take_usb_out", 0, 2),
                            ("take_usb_out", 2, 1)]  # fmt: skip
    with pytest.raises(ValueError, match="open_drawer"):
        BuildKeyframeDemosConfig(task="close_box,open_drawer")
    with pytest.raises(ValueError, match="episodes_per_task"):
        BuildKeyframeDemosConfig(episodes_per_task=0)
    assert "root" not in cfg.generation_params()


@pytest.fixture(scope="module")
def demo_dataset(tmp_path_factory, render_device):
    """A finished 4-episode build, made by resuming a build killed after its first shard."""
    import dataset_builders.keyframe_demos.build as build

    root = tmp_path_factory.mktemp("kf") / "demos"
    cfg = _cfg(root)
    run = build_killed_after_one_shard(build, "build_keyframe_demos", cfg)
    assert run.shards_after_kill == ["close_box-000000"]
    assert not run.root_after_kill
    assert run.root == root
    assert run.resumed == [
        ("close_box", 1),
        ("take_usb_out", 0),
        ("take_usb_out", 1),
    ]  # the finished one kept
    work = cfg.resolved_work_dir()
    assert not work.exists()
    return root


@pytest.mark.slow
@pytest.mark.render
def test_frames_are_the_demonstrators_keyframes(demo_dataset):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_scvla.envs.configuration_keyframes import DEMONSTRATOR_KEYFRAMES
    from lerobot_scvla.sim.keyframe_tasks.codec import encode_keyframe
    from lerobot_scvla.sim.keyframe_tasks.keyframe_world import demonstrator_keyframes

    ds = LeRobotDataset("local/kf_demos_test", root=demo_dataset)
    assert ds.meta.total_episodes == 4
    record = json.loads((demo_dataset / "meta" / "scvla_build.json").read_text())
    assert record["summary"] == "close_box 2/2, take_usb_out 2/2"
    assert tuple(ds.meta.features[keys.ACTION]["shape"]) == (10,)
    by_episode: dict[int, list[dict]] = {}
    for i in range(len(ds)):
        by_episode.setdefault(int(ds[i]["episode_index"]), []).append(ds[i])
    for e, frames in by_episode.items():
        task = "close_box" if e < 2 else "take_usb_out"
        seed = int(frames[0]["keyframe.task_seed"])
        assert seed == e % 2  # the train split's base is 0
        ext = frames[0][keys.EXTRINSICS].numpy().reshape(3, 4)
        plan = np.stack([encode_keyframe(k, "camera", ext) for k in demonstrator_keyframes(task, seed)])
        actions = np.stack([f[keys.ACTION].numpy() for f in frames])
        # the episode ends where the env reports success (at or before the demonstrator's last keyframe)
        assert len(frames) <= DEMONSTRATOR_KEYFRAMES[task]
        np.testing.assert_allclose(actions, plan[: len(frames)], atol=1e-5)
        assert [int(f[keys.OBS_KEYFRAME_INDEX]) for f in frames] == list(range(len(frames)))
        image = frames[0][keys.FRONT]
        assert tuple(image.shape) == (3, SIZE, SIZE) and float(image.std()) > 0.01
        assert frames[0]["task"] in ("close the box", "take the usb stick out of the computer")
        # the state is the tool pose the previous keyframe reached: frame k's state ~ action k-1's pose
        for prev, cur in zip(frames, frames[1:], strict=False):
            moved = np.linalg.norm(cur[keys.OBS_STATE].numpy()[:3] - prev[keys.ACTION].numpy()[:3])
            assert moved < 0.01, moved


@pytest.mark.slow
@pytest.mark.render
def test_a_rerun_of_a_finished_build_returns_it(demo_dataset):
    from dataset_builders.keyframe_demos.build import build_keyframe_demos

    before = (demo_dataset / "meta" / "info.json").stat().st_mtime_ns
    assert build_keyframe_demos(_cfg(demo_dataset)) == demo_dataset
    assert (demo_dataset / "meta" / "info.json").stat().st_mtime_ns == before
    with pytest.raises(FileExistsError, match="overwrite"):
        build_keyframe_demos(_cfg(demo_dataset, episodes_per_task=3))


@pytest.mark.slow
@pytest.mark.render
def test_act_trains_on_the_demonstrations_and_runs_in_lerobot_eval(demo_dataset, tmp_path):
    train_dir = tmp_path / "act"
    train = [
        venv_command("lerobot-train"), "--policy.type=act", "--policy.device=cpu",
        "--policy.push_to_hub=false", "--policy.pretrained_backbone_weights=null", "--policy.use_vae=false",
        "--policy.chunk_size=1", "--policy.n_action_steps=1", "--policy.dim_model=32", "--policy.n_heads=2",
        "--policy.dim_feedforward=64", "--policy.n_encoder_layers=1", "--policy.n_decoder_layers=1",
        "--dataset.repo_id=local/kf_demos_test", f"--dataset.root={demo_dataset}", "--steps=4",
        "--batch_size=4", "--num_workers=0", "--save_freq=4", "--log_freq=2", "--wandb.enable=false",
        f"--output_dir={train_dir}",
    ]  # fmt: skip
    proc = subprocess.run(train, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    ckpt = train_dir / "checkpoints" / "last" / "pretrained_model"
    config = json.loads((ckpt / "config.json").read_text())
    assert {keys.FRONT, keys.OBS_STATE} <= set(config["input_features"])
    # scvla-eval-keyframes scores it offline on the demonstrations' keyframes, per task and keyframe index
    from lerobot_scvla.robot.keyframe_eval_cli import EvalKeyframesConfig, run

    cfg = EvalKeyframesConfig("local/kf_demos_test", str(demo_dataset), policies={"ACT": str(ckpt)})
    data = run(cfg, command=["scvla-eval-keyframes"])
    scored = data["rows"][0]["per_keyframe"]
    assert len(scored) == data["dataset"]["keyframes"] > 0 and data["rows"][0]["gripper_accuracy"] is not None
    assert {k["task"] for k in scored} == {"close the box", "take the usb stick out of the computer"}
    assert [k["frame_index"] for k in scored if k["episode_index"] == 0] == list(
        range(sum(k["episode_index"] == 0 for k in scored))
    )  # one frame per keyframe: the frame index is the keyframe's
    out_dir = tmp_path / "eval"
    evaluate = [
        venv_command("lerobot-eval"), f"--policy.path={ckpt}", "--policy.device=cpu",
        "--env.type=sapien_keyframes", "--env.task=close_box", f"--env.image_size={SIZE}",
        "--eval.n_episodes=1", "--eval.batch_size=1", "--eval.use_async_envs=false", "--seed=0",
        f"--output_dir={out_dir}",
    ]  # fmt: skip
    proc = subprocess.run(evaluate, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    info = json.loads((out_dir / "eval_info.json").read_text())
    assert info["per_group"]["close_box"]["n_episodes"] == 1
