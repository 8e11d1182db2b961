"""The learned experts as the slow system asks them: position, reasoning, rotation, as the cause demands."""

import numpy as np
import pytest
import torch

from tests.experts.conftest import plane_view

NORMAL = np.array([0.3, -0.2, -1.0]) / np.linalg.norm([0.3, -0.2, -1.0])


@pytest.fixture(scope="module")
def expert(position_checkpoint):
    from lerobot_scvla.experts.learned import LearnedExpert

    return LearnedExpert.from_path(position_checkpoint)


@pytest.fixture(scope="module")
def view():
    return plane_view(NORMAL, 5.0, size=32, region=(8, 16, 10, 18))[0]


def _failed(view, u: int = 5, v: int = 5, up=(0.0, 0.0, 1.0)):
    point = view.points[v, u]
    return np.concatenate([point, up, [1.0, 0.0, 0.0]])


def test_position_cause_moves_the_point_and_keeps_the_rotation(expert, view):
    from lerobot_scvla.schema import FailureCause

    failed = _failed(view, up=(0.0, 0.6, 0.8))
    fb = expert.propose_for_view(FailureCause.POSITION, view, failed, 3)
    assert len(fb) == 3 and fb.poses.shape == (3, 9)
    np.testing.assert_allclose(fb.poses[:, 3:6], np.tile([0.0, 0.6, 0.8], (3, 1)))
    for p in fb.poses:  # every point lies on the depth surface
        u, v = view.pixel_of(p[:3])
        np.testing.assert_allclose(p[:3], view.points[v, u])
    assert [c.expert for c in fb.calls] == ["position", "reasoning"]
    assert fb.calls[0].answered_by == "position_net"
    assert fb.calls[1].answered_by == "offline_rule: no endpoint configured"
    assert len(fb.calls[0].candidates) == expert.config.top_k
    assert all(len(c) == 9 for call in fb.calls for c in call.candidates)


def test_rotation_cause_keeps_the_point_and_takes_the_surface_normal(expert, view):
    from lerobot_scvla.experts.metrics import angle_errors
    from lerobot_scvla.schema import FailureCause

    failed = _failed(view, 20, 12)
    fb = expert.propose_for_view(FailureCause.ROTATION, view, failed, 3)
    assert [c.expert for c in fb.calls] == ["rotation"] and fb.calls[0].answered_by == "pca_box"
    assert float(angle_errors(fb.poses[0, 3:6], NORMAL)[0]) < 1.0
    np.testing.assert_allclose(fb.poses[0, :3], failed[:3], atol=1e-9)


def test_both_cause_asks_position_then_rotation_at_the_selected_points(expert, view):
    from lerobot_scvla.experts.metrics import angle_errors
    from lerobot_scvla.schema import FailureCause

    fb = expert.propose_for_view(FailureCause.BOTH, view, _failed(view), 2)
    assert [c.expert for c in fb.calls] == ["position", "reasoning", "rotation"]
    assert np.all(angle_errors(fb.poses[:, 3:6], np.tile(NORMAL, (2, 1))) < 2.0)
    reasoning = np.asarray(fb.calls[1].candidates)
    np.testing.assert_allclose(fb.poses[:, :3], reasoning[:, :3], atol=1e-5)  # rotation at the chosen points
    with pytest.raises(ValueError, match="succeeded"):
        expert.propose_for_view(FailureCause.NONE, view, _failed(view), 2)


def test_zero_shot_poses_are_valid(expert, view):
    fb = expert.zero_shot(view, 4)
    assert fb.poses.shape == (4, 9)
    np.testing.assert_allclose(np.linalg.norm(fb.poses[:, 3:6], axis=1), 1.0)
    np.testing.assert_allclose(np.sum(fb.poses[:, 3:6] * fb.poses[:, 6:9], axis=1), 0.0, atol=1e-9)
    assert expert.last_selection is not None and expert.last_selection.question.startswith("Which of")


def test_scvla_policy_makes_the_learned_expert(position_checkpoint):
    from lerobot_scvla.experts.factory import EXPERTS, ExpertsConfig, make_expert
    from lerobot_scvla.experts.learned import LearnedExpert
    from lerobot_scvla.policy.configuration_scvla import SCVLAConfig

    assert "learned" in EXPERTS
    cfg = SCVLAConfig(experts=ExpertsConfig(name="learned", path=str(position_checkpoint)), device="cpu")
    assert isinstance(make_expert(cfg.experts), LearnedExpert)
    with pytest.raises(ValueError, match=r"--policy\.experts\.path"):
        make_expert(ExpertsConfig(name="learned"))


def test_experts_json_configures_the_bundle(position_checkpoint, tmp_path):
    import shutil

    from lerobot_scvla.experts.learned import LearnedExpert, LearnedExpertConfig

    bundle = tmp_path / "bundle"
    shutil.copytree(position_checkpoint, bundle)
    LearnedExpertConfig(top_k=3).save(bundle)
    assert LearnedExpert.from_path(bundle).config.top_k == 3


def test_slow_observation_is_what_the_expert_reads(expert, view):
    from lerobot_scvla.policy.slow_system import PoseNormalizer, SlowObservation
    from lerobot_scvla.schema import FailureCause

    obs = SlowObservation(
        task=view.task,
        images={"front": torch.from_numpy(view.rgb).permute(2, 0, 1).float() / 255.0},
        executed_pose=_failed(view),
        normalizer=PoseNormalizer(np.ones(9), np.zeros(9)),
        depth=view.depth.astype(np.float64),
        intrinsics=view.intrinsics,
        extrinsics=view.extrinsics,
    )
    fb = expert.propose(FailureCause.POSITION, obs, _failed(view), 2)
    ref = expert.propose_for_view(FailureCause.POSITION, view, _failed(view), 2)
    np.testing.assert_allclose(fb.poses, ref.poses)
    obs.depth = None
    with pytest.raises(ValueError, match="depth and intrinsics"):
        expert.propose(FailureCause.POSITION, obs, _failed(view), 2)
