"""``scvla_view_augment``: a random virtual rotation of the camera for training frames, labels included.

A camera that turns about its optical centre by ``R`` sees the same scene through the homography
``H = K R K^-1`` (exact for every depth), and every camera-frame fact of the frame turns with it: a point
``p`` becomes ``R p``, a direction ``d`` becomes ``R d``, a depth ``z`` at pixel ``u`` becomes
``(R z K^-1 [u, 1])_z``, the world->camera extrinsics ``[R_e | t_e]`` become ``R [R_e | t_e]``. So one
recorded frame gives a new, physically consistent frame for every small ``R``: the object sits elsewhere in
the image and the answer moves with it. It is the augmentation a fast system that memorizes its training
scenes needs (keyframe tasks: 0.4 cm on its own frames, ~5 cm on new scenes; ``docs/keyframe_tasks.md``)
and that LeRobot's ``image_transforms`` cannot do, since they do not move the labels.

Applied only to frames that carry an ``action`` (training and LeRobot's validation batches; an env's or a
robot's observation never does), each frame its own rotation (yaw, pitch and roll each uniform in
``[-max_deg, max_deg]``, from torch's global generator, so ``lerobot-train --seed`` fixes them). Pixels
that the turned camera sees outside the recorded image are black (depth 0). Poses must be in the camera's
frame, the library's contract (``docs/contracts.md``); a dataset of base-frame keyframes
(``--pose_frame=base``) must leave it off.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, override

import torch
import torch.nn.functional as F  # noqa: N812
from lerobot.lerobot_types import EnvTransition, TransitionKey
from lerobot.processor import ProcessorStepRegistry

from lerobot_scvla import keys
from lerobot_scvla import pose as pose_lib
from lerobot_scvla.policy.configuration_blocks import check_view_rotation_deg
from lerobot_scvla.policy.processor_steps import SameFeaturesStep

POSE_KEYS = (keys.OBS_STATE, keys.ATTEMPT_POSE, keys.CANDIDATES)
"""Observation keys whose rows start with a camera-frame pose (point, up, forward), turned with the camera."""


def rotation_from_angles(angles_deg: torch.Tensor) -> torch.Tensor:
    """``(B, 3, 3)``: the camera rotations ``Rz(roll) @ Ry(yaw) @ Rx(pitch)`` of ``(B, 3)`` degrees.

    The order of the angles is ``(pitch, yaw, roll)``: about the camera's x (right), y (down) and z
    (forward) axes.
    """
    a = torch.deg2rad(angles_deg.to(torch.float64))
    c, s = torch.cos(a), torch.sin(a)
    one, zero = torch.ones_like(c[:, 0]), torch.zeros_like(c[:, 0])
    rx = torch.stack([one, zero, zero, zero, c[:, 0], -s[:, 0], zero, s[:, 0], c[:, 0]], -1).view(-1, 3, 3)
    ry = torch.stack([c[:, 1], zero, s[:, 1], zero, one, zero, -s[:, 1], zero, c[:, 1]], -1).view(-1, 3, 3)
    rz = torch.stack([c[:, 2], -s[:, 2], zero, s[:, 2], c[:, 2], zero, zero, zero, one], -1).view(-1, 3, 3)
    return rz @ ry @ rx


def rotate_pose_rows(rows: torch.Tensor, rotation: torch.Tensor) -> torch.Tensor:
    """Turns the camera-frame pose at the start of every row (``(B, ..., >= 9)``) by ``(B, 3, 3)``.

    The point, the up and the forward directions are turned; any further column (the gripper) is kept.
    """
    r = rotation.to(rows.dtype)
    flat = rows.reshape(rows.shape[0], -1, rows.shape[-1])
    new = flat.clone()
    for start in range(0, pose_lib.POSE_DIM, 3):
        new[..., start : start + 3] = torch.einsum("bij,bnj->bni", r, flat[..., start : start + 3])
    return new.reshape(rows.shape)


def _source_pixels(
    intrinsics: torch.Tensor, rotation: torch.Tensor, height: int, width: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """For every pixel of the turned view, its ray in the recorded camera's frame and its pixel there."""
    dtype = torch.float64
    v, u = torch.meshgrid(torch.arange(height, dtype=dtype), torch.arange(width, dtype=dtype), indexing="ij")
    pix = torch.stack([u, v, torch.ones_like(u)], -1).reshape(1, -1, 3)  # (1, HW, 3)
    k = intrinsics.to(dtype)
    rays_new = torch.einsum("bij,bnj->bni", torch.linalg.inv(k), pix.expand(k.shape[0], -1, -1))
    rays_old = torch.einsum("bji,bnj->bni", rotation.to(dtype), rays_new)  # R^T: back to the recorded frame
    proj = torch.einsum("bij,bnj->bni", k, rays_old)
    src = proj[..., :2] / proj[..., 2:3].clamp_min(1e-9)
    src = torch.where(proj[..., 2:3] > 0, src, torch.full_like(src, -1e6))
    return rays_old, src


def _grid(src: torch.Tensor, height: int, width: int) -> torch.Tensor:
    """grid_sample's normalized grid (``align_corners=True``: pixel centres at integer coordinates)."""
    gx = 2.0 * src[..., 0] / max(width - 1, 1) - 1.0
    gy = 2.0 * src[..., 1] / max(height - 1, 1) - 1.0
    return torch.stack([gx, gy], -1).reshape(src.shape[0], height, width, 2)


def warp_image(image: torch.Tensor, intrinsics: torch.Tensor, rotation: torch.Tensor) -> torch.Tensor:
    """The ``(B, C, H, W)`` image as the camera turned by ``rotation`` sees it (bilinear; outside: 0)."""
    height, width = image.shape[-2:]
    _, src = _source_pixels(intrinsics, rotation, height, width)
    grid = _grid(src, height, width).to(image.dtype)
    return F.grid_sample(image, grid, mode="bilinear", padding_mode="zeros", align_corners=True)


def warp_depth(depth: torch.Tensor, intrinsics: torch.Tensor, rotation: torch.Tensor) -> torch.Tensor:
    """The ``(B, 1, H, W)`` depth (metres, 0 = none) as the turned camera measures it (nearest sample)."""
    height, width = depth.shape[-2:]
    rays_old, src = _source_pixels(intrinsics, rotation, height, width)
    grid = _grid(src, height, width).to(depth.dtype)
    z_old = F.grid_sample(depth, grid, mode="nearest", padding_mode="zeros", align_corners=True)
    # The sampled point is z_old * ray / ray_z in the recorded frame; its depth in the turned frame is
    # z_old * (R ray)_z / ray_z, and R ray is the turned frame's ray of this pixel, whose z is 1.
    scale = (1.0 / rays_old[..., 2].clamp_min(1e-9)).reshape(depth.shape[0], 1, height, width)
    return z_old * scale.to(depth.dtype)


@ProcessorStepRegistry.register(name="scvla_view_augment")
@dataclass
class ViewAugmentStep(SameFeaturesStep):
    """Turns the camera of every training frame by a random small rotation (see the module docstring).

    Attributes:
        max_deg: the largest yaw, pitch and roll (degrees); ``0`` turns the step off.
        rgb_keys: RGB images of the frame's camera (``(B, 3, H, W)``), warped bilinearly.
        depth_key: the frame's depth image (``(B, 1, H, W)``, metres), warped and re-measured.
        intrinsics_key: the camera's ``3 x 3`` matrix (of the recorded images' size).
    """

    max_deg: float = 0.0
    rgb_keys: list[str] = field(default_factory=lambda: list(keys.RGB_KEYS))
    depth_key: str = keys.DEPTH
    intrinsics_key: str = keys.INTRINSICS

    def __post_init__(self) -> None:
        check_view_rotation_deg(self.max_deg)

    @override
    def __call__(self, transition: EnvTransition) -> EnvTransition:
        action = transition.get(TransitionKey.ACTION)
        obs = transition.get(TransitionKey.OBSERVATION)
        if self.max_deg == 0.0 or not isinstance(action, torch.Tensor) or not obs:
            return transition
        intrinsics = obs.get(self.intrinsics_key)
        if not isinstance(intrinsics, torch.Tensor):
            raise KeyError(
                f"--policy.augment.view_rotation_deg={self.max_deg} turns the camera, which needs its "
                f"intrinsics ({self.intrinsics_key!r}) in every training frame; the batch has "
                f"{sorted(obs)}. Build the dataset with the library's builders, or set it to 0."
            )
        if action.ndim < 2:
            raise ValueError("scvla_view_augment expects batched frames (after the add-batch-dim step).")
        batch = int(action.shape[0])
        k = intrinsics.reshape(batch, 3, 3).to(torch.float64)
        angles = (torch.rand(batch, 3, dtype=torch.float64) * 2.0 - 1.0) * self.max_deg
        rotation = rotation_from_angles(angles).to(k.device)
        obs = dict(obs)
        for key in self.rgb_keys:
            if isinstance(obs.get(key), torch.Tensor):
                obs[key] = warp_image(obs[key].float(), k, rotation).clamp(0.0, 1.0)
        if isinstance(obs.get(self.depth_key), torch.Tensor):
            obs[self.depth_key] = warp_depth(obs[self.depth_key].float(), k, rotation)
        for key in POSE_KEYS:
            value = obs.get(key)
            if isinstance(value, torch.Tensor) and value.shape[-1] >= pose_lib.POSE_DIM:
                obs[key] = rotate_pose_rows(value.reshape(batch, -1, value.shape[-1]), rotation).reshape(
                    value.shape
                )
        extrinsics = obs.get(keys.EXTRINSICS)
        if isinstance(extrinsics, torch.Tensor):
            turned = rotation.to(extrinsics.dtype) @ extrinsics.reshape(batch, 3, 4)
            obs[keys.EXTRINSICS] = turned.reshape(extrinsics.shape)
        new = transition.copy()
        new[TransitionKey.OBSERVATION] = obs
        if action.shape[-1] >= pose_lib.POSE_DIM:
            new[TransitionKey.ACTION] = rotate_pose_rows(
                action.reshape(batch, -1, action.shape[-1]), rotation
            ).reshape(action.shape)
        return new

    @override
    def get_config(self) -> dict[str, Any]:
        return {
            "max_deg": self.max_deg,
            "rgb_keys": list(self.rgb_keys),
            "depth_key": self.depth_key,
            "intrinsics_key": self.intrinsics_key,
        }
