"""The 7-DoF action (pose and gripper_open): codec, grammar, training and decoding on a keyframe dataset."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from lerobot_scvla.policy.text import pose_text, prompts
from tests.policy.conftest import small_config


def test_the_gripper_answer_renders_parses_and_reads_back():
    bins = [3, -4, 40, 0, 0, 50, 50, 0, -49]
    for gripper_bin, word, value in ((50, "open", 1.0), (-49, "closed", -1.0)):
        values = prompts.pose_answer([*bins, gripper_bin])
        assert values[-1] == word
        text = prompts.render_answer(prompts.FAST, values)
        assert text.endswith(f"the gripper forward 3D direction is [50, 0, -49], and the gripper is {word}.")
        parsed = pose_text.POSE_GRIPPER_ANSWER_GRAMMAR.parse(text)
        np.testing.assert_allclose(pose_text.answer_values(parsed), [*pose_text.dequantize(bins), value])
    # The 9-float answer is unchanged, and a gripper word cannot end it.
    assert prompts.render_answer(prompts.FAST, prompts.pose_answer(bins)) == pose_text.render_pose_answer(
        bins
    )
    with pytest.raises(pose_text.AnswerParseError):
        pose_text.POSE_ANSWER_GRAMMAR.parse(text)
    assert prompts.family_grammars(True)[prompts.DETECT] is prompts.DETECT_GRAMMAR


@pytest.fixture(scope="module")
def keyframe_dataset(tmp_path_factory):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from dataset_builders.keyframes.build import build_keyframes
    from dataset_builders.keyframes.config import BuildKeyframesConfig
    from lerobot_scvla.robot.camera_calibration import CameraCalibration
    from lerobot_scvla.testing.recordings import SO101_NAMES, so101_pick_joints, write_recording

    tmp = tmp_path_factory.mktemp("gripper")
    episodes = [so101_pick_joints(seed).state for seed in range(3)]
    rng = np.random.default_rng(0)
    images = [rng.integers(0, 255, (len(s), 64, 64, 3), dtype=np.uint8) for s in episodes]
    write_recording(tmp / "rec", episodes, SO101_NAMES, repo_id="local/rec", images=images)
    camera_from_base = np.eye(4)
    camera_from_base[:3, :3] = [[0, -1, 0], [0, 0, -1], [1, 0, 0]]
    camera_from_base[:3, 3] = [0.0, 0.2, 0.6]
    (tmp / "camera.json").write_text(json.dumps(CameraCalibration(camera_from_base).to_json()))
    build_keyframes(
        BuildKeyframesConfig(
            repo_id="local/rec",
            root=str(tmp / "rec"),
            output_repo_id="local/kf",
            output_root=str(tmp / "kf"),
            camera_calibration=str(tmp / "camera.json"),
        )
    )
    return LeRobotDataset("local/kf", root=tmp / "kf")


def test_a_policy_on_a_keyframe_dataset_trains_and_answers_the_7dof_action(keyframe_dataset):
    from lerobot.policies.factory import make_policy, make_pre_post_processors

    ds = keyframe_dataset
    torch.manual_seed(0)
    cfg = small_config(optimizer_lr=3e-3)
    policy = make_policy(cfg, ds_meta=ds.meta)
    assert cfg.with_gripper and cfg.action_dim == 10
    pre, post = make_pre_post_processors(cfg, dataset_stats=ds.meta.stats)
    # Two keyframes with the same image would be ambiguous: learn one closed and one open frame.
    closed = next(i for i in range(len(ds)) if float(ds[i]["action"][9]) == 0.0)
    opened = next(i for i in range(len(ds)) if float(ds[i]["action"][9]) == 1.0)
    batch = pre(torch.utils.data.default_collate([ds[closed], ds[opened]]))
    answer = batch["scvla.prompts"][0][prompts.FAST]["answer"]
    assert answer[-1] == "closed" and batch["scvla.prompts"][1][prompts.FAST]["answer"][-1] == "open"
    optim = torch.optim.AdamW(policy.get_optim_params(), lr=3e-3)
    policy.train()
    for _ in range(60):
        loss, _ = policy.forward(batch)
        optim.zero_grad()
        loss.backward()
        optim.step()
    assert float(loss.detach()) < 0.5
    raw = torch.utils.data.default_collate([ds[closed], ds[opened]])
    env_batch = pre({cfg.front_key: raw[cfg.front_key], "task": raw["task"]})
    policy.reset()
    action = post(policy.select_action(env_batch))
    assert tuple(action.shape) == (2, 10)
    assert action[:, 9].tolist() == [0.0, 1.0]
    # The pose part is the keyframe's, within a few bins of the MIN_MAX range.
    span = ds.meta.stats["action"]["max"][:9] - ds.meta.stats["action"]["min"][:9]
    error = (action[:, :9] - raw["action"][:, :9]).abs() / torch.as_tensor(span).clamp(min=1e-6)
    assert float(error.max()) < 0.1


def test_a_stop_row_of_the_7dof_action_keeps_a_gripper_value():
    from lerobot.processor import TransitionKey

    from lerobot_scvla.policy.processor_steps import StopPoseStep

    action = torch.tensor([[float("nan")] * 10, [0, 0, 1, 0, 0, 2, 3, 0, 0, 0.0]])
    out = StopPoseStep()({TransitionKey.ACTION: action})[TransitionKey.ACTION]
    assert out.shape == (2, 10) and not torch.isnan(out).any()
    assert out[0, 9] == 1.0 and out[1, 9] == 0.0
    np.testing.assert_allclose(out[1, 3:6].numpy(), [0, 0, 1], atol=1e-6)  # orthonormalized up


def test_the_config_checks_the_action_against_gripper_action():
    from lerobot.configs.types import FeatureType, PolicyFeature

    cfg = small_config(gripper_action=False)
    cfg.input_features = {cfg.front_key: PolicyFeature(type=FeatureType.VISUAL, shape=(3, 64, 64))}
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(10,))}
    with pytest.raises(ValueError, match="expected 9"):
        cfg.validate_features()
    cfg.gripper_action = None
    cfg.validate_features()
    assert cfg.action_dim == 10
