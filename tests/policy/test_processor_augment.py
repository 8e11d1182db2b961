"""The view augmentation: the image, the depth and every camera-frame fact turn with one camera rotation."""

import numpy as np
import pytest
import torch
from lerobot.lerobot_types import TransitionKey

from lerobot_scvla import keys
from lerobot_scvla import pose as pose_lib
from lerobot_scvla.policy.configuration_blocks import AugmentConfig
from lerobot_scvla.policy.processor_augment import (
    ViewAugmentStep,
    rotate_pose_rows,
    rotation_from_angles,
    warp_depth,
    warp_image,
)
from tests.policy.conftest import env_observation, make_small_policy, raw_batch

SIZE = 96
K = torch.tensor([[80.0, 0.0, 47.5], [0.0, 80.0, 47.5], [0.0, 0.0, 1.0]], dtype=torch.float64)


def _project(point: torch.Tensor) -> torch.Tensor:
    uvw = K @ point
    return uvw[:2] / uvw[2]


def _blob(uv: torch.Tensor) -> torch.Tensor:
    v, u = torch.meshgrid(
        torch.arange(SIZE, dtype=torch.float64), torch.arange(SIZE, dtype=torch.float64), indexing="ij"
    )
    g = torch.exp(-((u - uv[0]) ** 2 + (v - uv[1]) ** 2) / (2 * 2.0**2))
    return g[None, None].float().expand(1, 3, SIZE, SIZE).contiguous()


def _centroid(image: torch.Tensor) -> torch.Tensor:
    w = image[0, 0].double()
    v, u = torch.meshgrid(
        torch.arange(SIZE, dtype=torch.float64), torch.arange(SIZE, dtype=torch.float64), indexing="ij"
    )
    return torch.stack([(w * u).sum() / w.sum(), (w * v).sum() / w.sum()])


def test_rotation_is_orthonormal_and_zero_is_identity():
    r = rotation_from_angles(torch.tensor([[3.0, -4.0, 5.0], [0.0, 0.0, 0.0]]))
    torch.testing.assert_close(r[0] @ r[0].T, torch.eye(3, dtype=torch.float64))
    assert torch.det(r[0]).item() == pytest.approx(1.0)
    torch.testing.assert_close(r[1], torch.eye(3, dtype=torch.float64))


@pytest.mark.parametrize("angles", [(0.0, 6.0, 0.0), (-5.0, 0.0, 0.0), (4.0, -3.0, 8.0)])
def test_a_point_moves_in_the_image_where_its_turned_projection_lands(angles):
    point = torch.tensor([0.12, -0.05, 0.9], dtype=torch.float64)
    rotation = rotation_from_angles(torch.tensor([angles]))
    warped = warp_image(_blob(_project(point)), K[None], rotation)
    expected = _project(rotation[0] @ point)
    assert torch.linalg.norm(_centroid(warped) - expected).item() < 0.3
    assert torch.linalg.norm(expected - _project(point)).item() > 3.0  # the rotation did move it


def test_depth_is_measured_again_by_the_turned_camera():
    # A wall at z = 1.5 m seen by the recorded camera; the turned camera sees the same plane tilted.
    depth = torch.full((1, 1, SIZE, SIZE), 1.5)
    rotation = rotation_from_angles(torch.tensor([[0.0, 7.0, 0.0]]))
    warped = warp_depth(depth, K[None], rotation)
    # The point the turned camera sees at its centre pixel is on the ray (0, 0, 1) in its frame, which is
    # R^T (0, 0, 1) in the recorded one; it hits the wall at t = 1.5 / (R^T e_z)_z.
    ray_old = rotation[0].T @ torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64)
    centre = warped[0, 0, 47:49, 47:49].mean().item()
    assert centre == pytest.approx(1.5 / ray_old[2].item(), rel=1e-4)
    assert (warped[0, 0, :, -1] == 0).all() or (warped[0, 0, :, 0] == 0).all()  # outside: no depth


def test_pose_rows_turn_their_point_and_directions_and_keep_the_gripper():
    rotation = rotation_from_angles(torch.tensor([[2.0, 3.0, 4.0]]))
    rows = torch.arange(10, dtype=torch.float32).reshape(1, 1, 10)
    turned = rotate_pose_rows(rows, rotation)
    r = rotation[0].float()
    for start in (0, 3, 6):
        torch.testing.assert_close(turned[0, 0, start : start + 3], r @ rows[0, 0, start : start + 3])
    assert turned[0, 0, 9] == rows[0, 0, 9]


def test_the_world_pose_of_every_label_is_unchanged(dataset):
    torch.manual_seed(1)
    step = ViewAugmentStep(max_deg=10.0)
    batch = raw_batch(dataset, list(range(4)))
    obs = {k: v for k, v in batch.items() if k.startswith("observation.")}
    transition = {TransitionKey.OBSERVATION: obs, TransitionKey.ACTION: batch[keys.ACTION]}
    out = step(transition)
    new_obs, new_action = out[TransitionKey.OBSERVATION], out[TransitionKey.ACTION]
    assert not torch.allclose(new_action, batch[keys.ACTION])
    assert not torch.allclose(new_obs[keys.FRONT], obs[keys.FRONT])
    for i in range(4):
        before_e = obs[keys.EXTRINSICS][i].numpy().reshape(3, 4)
        after_e = new_obs[keys.EXTRINSICS][i].numpy().reshape(3, 4)
        for key, old, new in (
            ("action", batch[keys.ACTION][i], new_action[i]),
            ("attempt", obs[keys.ATTEMPT_POSE][i], new_obs[keys.ATTEMPT_POSE][i]),
        ):
            world_before = pose_lib.camera_to_world(old.numpy()[: pose_lib.POSE_DIM], before_e)
            world_after = pose_lib.camera_to_world(new.numpy()[: pose_lib.POSE_DIM], after_e)
            np.testing.assert_allclose(world_after, world_before, atol=1e-4, err_msg=key)


def test_inference_observations_and_zero_degrees_pass_through(dataset):
    obs = env_observation(dataset, [0, 1], attempt=0)
    assert ViewAugmentStep(max_deg=10.0)({TransitionKey.OBSERVATION: obs})[TransitionKey.OBSERVATION] is obs
    batch = raw_batch(dataset, [0, 1])
    transition = {TransitionKey.OBSERVATION: dict(obs), TransitionKey.ACTION: batch[keys.ACTION]}
    assert ViewAugmentStep(max_deg=0.0)(transition) is transition


def test_training_frames_without_intrinsics_are_refused_with_the_fix(dataset):
    batch = raw_batch(dataset, [0, 1])
    obs = {keys.FRONT: batch[keys.FRONT]}
    with pytest.raises(KeyError, match="view_rotation_deg.*intrinsics"):
        ViewAugmentStep(max_deg=5.0)({TransitionKey.OBSERVATION: obs, TransitionKey.ACTION: batch["action"]})


def test_the_step_reads_the_intrinsics_and_depth_under_the_experts_keys(dataset):
    batch = raw_batch(dataset, [0, 1])
    obs = {k: v for k, v in batch.items() if k.startswith("observation.")}
    obs["observation.cam.K"], obs["observation.cam.depth"] = obs.pop(keys.INTRINSICS), obs.pop(keys.DEPTH)
    step = ViewAugmentStep(max_deg=5.0, depth_key="observation.cam.depth", intrinsics_key="observation.cam.K")
    out = step({TransitionKey.OBSERVATION: obs, TransitionKey.ACTION: batch[keys.ACTION]})
    assert not torch.allclose(
        out[TransitionKey.OBSERVATION]["observation.cam.depth"], obs["observation.cam.depth"]
    )
    with pytest.raises(KeyError, match="observation.cam.K"):
        step(
            {
                TransitionKey.OBSERVATION: {keys.FRONT: obs[keys.FRONT]},
                TransitionKey.ACTION: batch[keys.ACTION],
            }
        )


def test_the_config_bounds_the_rotation():
    with pytest.raises(ValueError, match="view_rotation_deg"):
        AugmentConfig(view_rotation_deg=60.0)
    with pytest.raises(ValueError, match="view_rotation_deg"):
        AugmentConfig(view_rotation_deg=-1.0)
    with pytest.raises(ValueError, match="view_rotation_deg"):
        ViewAugmentStep(max_deg=45.0)  # a saved pipeline edited by hand is checked too


def test_the_policy_trains_on_turned_frames_and_the_pipeline_reloads(dataset, tmp_path):
    from lerobot.policies.factory import make_pre_post_processors

    policy, pre, post = make_small_policy(dataset, augment={"view_rotation_deg": 5.0})
    names = [s.__class__._registry_name for s in pre.steps]
    assert names.index("scvla_view_augment") < names.index("scvla_resize_images")
    raw = raw_batch(dataset, list(range(6)))
    torch.manual_seed(0)
    a = pre(dict(raw))
    torch.manual_seed(1)
    b = pre(dict(raw))
    assert a["scvla.prompts"] != b["scvla.prompts"]  # the answers moved with the views
    loss, _ = policy.forward(a)
    assert torch.isfinite(loss)
    pre.save_pretrained(tmp_path)
    post.save_pretrained(tmp_path)
    pre2, _ = make_pre_post_processors(policy.config, pretrained_path=str(tmp_path))
    step = next(s for s in pre2.steps if s.__class__._registry_name == "scvla_view_augment")
    assert step.max_deg == 5.0
    assert (step.depth_key, step.intrinsics_key) == (policy.config.experts.depth_key, keys.INTRINSICS)
