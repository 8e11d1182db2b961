"""Geometric stand-in experts of the slow system (``--policy.experts.name=depth`` / ``repeat``).

Simple experts behind the :class:`~lerobot_scvla.experts.base.Expert` interface, seeing only the depth map and
the camera (the real experts are :mod:`lerobot_scvla.experts.learned`'s):

* ``depth`` (:class:`DepthSurfaceExpert`): contact points on the depth surface around the failed contact
  point (off the support plane: :mod:`lerobot_scvla.experts.support`), with ``up = -(surface normal)``
  estimated from the depth map. Position errors move the point
  (rings around the failed pixel) and keep the failed orientation; rotation errors keep the point (within
  the paper's 5-pixel box) and take the local normal; ``both`` does both.
* ``repeat`` (:class:`RepeatExpert`): the failed pose itself (a baseline: correction without feedback).
"""

from __future__ import annotations

import math
import time
from typing import override

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla import pose as pose_lib
from lerobot_scvla.camera import back_project, normal_map
from lerobot_scvla.experts.base import Expert, ExpertFeedback, ExpertObservation
from lerobot_scvla.experts.support import support_mask
from lerobot_scvla.rollout_log import ExpertCall
from lerobot_scvla.schema import FailureCause

_GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))
ROTATION_BOX_PX = 5
"""The paper's rotation expert searches a box this many pixels around the contact point."""


def expert_feedback(
    name: str, poses: list[NDArray[np.float64]], scores: list[float], start: float
) -> ExpertFeedback:
    """The feedback of expert ``name``: its candidates, best first, and the call for the rollout log.

    Args:
        name: the expert's name.
        poses: its candidate poses (camera frame, scene units).
        scores: their scores.
        start: ``time.perf_counter()`` when the call began.
    """
    arr = np.asarray(poses, dtype=np.float64).reshape(-1, pose_lib.POSE_DIM)
    sc = np.asarray(scores, dtype=np.float64).reshape(-1)
    call = ExpertCall(
        expert=name,
        candidates=arr.round(6).tolist(),
        scores=sc.round(6).tolist(),
        answered_by=name,
        seconds=time.perf_counter() - start,
    )
    return ExpertFeedback(arr, sc, [call])


class RepeatExpert(Expert):
    """Returns the failed pose (correction without expert feedback)."""

    name = "repeat"

    @override
    def propose(
        self, cause: FailureCause, obs: ExpertObservation, failed_pose: NDArray[np.float64], n: int
    ) -> ExpertFeedback:
        start = time.perf_counter()
        return expert_feedback(
            self.name, [np.asarray(failed_pose, np.float64)] * max(n, 1), [1.0] * max(n, 1), start
        )


def point_map(depth: NDArray[np.floating], intrinsics: NDArray[np.floating]) -> NDArray[np.float64]:
    """Back-projects a depth map (distance along the camera z axis) to ``(H, W, 3)`` camera-frame points.

    The depth expert's point map: :func:`lerobot_scvla.camera.back_project`, pixel ``(u, v)`` at its centre
    ``(u + 0.5, v + 0.5)`` like every other back-projection (it used to be half a pixel off).
    """
    return back_project(depth, intrinsics)


class DepthSurfaceExpert(Expert):
    """Candidates on the depth surface near the failed contact point (see the module docstring).

    Args:
        radius: ring spacing for position candidates, as a fraction of the image width.
    """

    name = "depth_surface"

    def __init__(self, radius: float = 0.06):
        self.radius = radius

    @override
    def propose(
        self, cause: FailureCause, obs: ExpertObservation, failed_pose: NDArray[np.float64], n: int
    ) -> ExpertFeedback:
        start = time.perf_counter()
        failed = np.asarray(failed_pose, dtype=np.float64)
        if obs.depth is None or obs.intrinsics is None or n <= 0:
            return RepeatExpert().propose(cause, obs, failed, n)
        depth = np.asarray(obs.depth, dtype=np.float64)
        h, w = depth.shape
        points = point_map(depth, obs.intrinsics)
        normals = normal_map(points)
        valid = np.isfinite(depth) & (depth > 0) & ~support_mask(depth, obs.intrinsics, obs.extrinsics)
        if not valid.any():
            return RepeatExpert().propose(cause, obs, failed, n)
        u0, v0 = self._failed_pixel(failed, obs.intrinsics, w, h)
        move = cause in (FailureCause.POSITION, FailureCause.BOTH)
        turn = cause in (FailureCause.ROTATION, FailureCause.BOTH)
        ring = max(1.0, self.radius * w) if move else ROTATION_BOX_PX / 2.0
        poses, scores = [], []
        for u, v, level in self._pixels(u0, v0, ring, 6 * n, w, h):
            if not valid[v, u]:
                continue
            normal = normals[v, u]
            if not np.any(normal):
                continue
            cand = failed.copy()
            if move:
                cand[pose_lib.POINT] = points[v, u]
            if turn:
                cand[pose_lib.UP] = -normal
            if not move and not turn:  # other: a small nudge of the point on the surface
                cand[pose_lib.POINT] = points[v, u]
            if np.linalg.norm(cand[pose_lib.UP]) < 1e-8:
                cand[pose_lib.UP] = -normal
            cand = pose_lib.orthonormalize(cand)
            poses.append(cand)
            scores.append(self._planarity(normals, valid, u, v) - 0.05 * level)
            if len(poses) >= 3 * n:
                break
        if not poses:
            return RepeatExpert().propose(cause, obs, failed, n)
        order = np.argsort(-np.asarray(scores), kind="stable")[:n]
        return expert_feedback(self.name, [poses[i] for i in order], [scores[i] for i in order], start)

    @staticmethod
    def _failed_pixel(
        failed: NDArray[np.float64], intrinsics: NDArray[np.floating], w: int, h: int
    ) -> tuple[float, float]:
        point = failed[pose_lib.POINT]
        if point[2] <= 1e-6:
            return (w - 1) / 2.0, (h - 1) / 2.0
        uv = pose_lib.project_point(point, np.asarray(intrinsics).reshape(3, 3))
        return float(np.clip(uv[0], 0, w - 1)), float(np.clip(uv[1], 0, h - 1))

    @staticmethod
    def _pixels(u0: float, v0: float, ring: float, count: int, w: int, h: int):
        """The failed pixel, then points on rings of growing radius (golden-angle spread)."""
        yield int(round(u0)), int(round(v0)), 0
        for j in range(1, count):
            level = 1 + (j - 1) // 6
            angle = j * _GOLDEN_ANGLE
            u = int(round(np.clip(u0 + level * ring * math.cos(angle), 0, w - 1)))
            v = int(round(np.clip(v0 + level * ring * math.sin(angle), 0, h - 1)))
            yield u, v, level

    @staticmethod
    def _planarity(
        normals: NDArray[np.float64], valid: NDArray[np.bool_], u: int, v: int, r: int = 2
    ) -> float:
        """Mean cosine between the normal at ``(u, v)`` and its neighbours' (1 = flat)."""
        h, w = valid.shape
        win = normals[max(0, v - r) : v + r + 1, max(0, u - r) : u + r + 1]
        ok = valid[max(0, v - r) : v + r + 1, max(0, u - r) : u + r + 1]
        if not ok.any():
            return 0.0
        return float(np.mean(win[ok] @ normals[v, u]))
