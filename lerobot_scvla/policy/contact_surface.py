"""The surface at an executed contact, fitted to the depth map (the cause prompt's optional surface fact).

With ``--policy.ablations.cause_surface=true`` the cause prompt quotes, beside the executed pose, the
direction the surface faces at the executed contact point: the rotation expert's plane fit
(:meth:`lerobot_scvla.experts.rotation.RotationExpert.best`) at the pixel the contact projects to, as an
approach direction (minus the outward normal). It is quoted in the bins of the pose's own ``up`` direction
(the same normalization), so an approach square to the surface reads as the same three numbers twice.

The processor (training, ``lerobot-eval``) and the slow system (:class:`~.slow_system.ModelSlowSystem`)
both compute it here, so the model reads the same fact in training and at test time.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla import pose as pose_lib
from lerobot_scvla.experts.rotation import RotationExpert
from lerobot_scvla.experts.views import RGBDView
from lerobot_scvla.policy.text import pose_text

_EXPERT = RotationExpert()


def contact_surface_up(
    depth: Any,
    intrinsics: Any,
    executed_pose: Any,
    extrinsics: Any = None,
) -> NDArray[np.float64] | None:
    """The approach direction square to the surface at ``executed_pose``'s contact (camera frame, unit).

    Args:
        depth: ``(H, W)`` (or ``(1, H, W)``, ``(H, W, 1)``) depth in metres.
        intrinsics: the depth map's 3x3 (or 9) camera matrix.
        executed_pose: the executed pose, 9 floats in the camera frame (scene units).
        extrinsics: world -> camera ``[R | t]`` (12 or 3x4 values), so the floor is told apart; or ``None``.

    Returns:
        ``(3,)`` minus the fitted plane's outward normal, or ``None`` when the depth map has nothing valid
        near the contact or no plane fits there.
    """
    pose = np.asarray(executed_pose, dtype=np.float64).reshape(-1)[: pose_lib.POSE_DIM]
    view = RGBDView.create(None, depth, intrinsics, extrinsics)
    if not view.valid.any():
        return None
    u, v = view.pixel_of(pose[pose_lib.POINT])
    frame = _EXPERT.best(view, u, v)
    return None if frame is None else np.asarray(frame.up, dtype=np.float64)


def surface_up_bins(
    surface_up: NDArray[np.floating] | None,
    scale: NDArray[np.floating],
    offset: NDArray[np.floating],
) -> list[int] | None:
    """The prompt bins of ``surface_up`` under the pose normalizer ``scale * raw + offset`` (its up slots).

    Args:
        surface_up: :func:`contact_surface_up`'s direction, or ``None``.
        scale: the normalizer's 9 (or more) pose scales.
        offset: the normalizer's 9 (or more) pose offsets.
    """
    if surface_up is None or not np.all(np.isfinite(surface_up)):
        return None
    s = np.asarray(scale, dtype=np.float64).reshape(-1)[pose_lib.UP]
    o = np.asarray(offset, dtype=np.float64).reshape(-1)[pose_lib.UP]
    return [int(b) for b in pose_text.quantize(np.asarray(surface_up, np.float64) * s + o)]


__all__ = ["contact_surface_up", "surface_up_bins"]
