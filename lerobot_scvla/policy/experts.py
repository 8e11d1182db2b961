"""Expert candidate generators of the slow system, by name (``--policy.expert``).

An :class:`Expert` sees only what a real robot has — the images, depth, the camera intrinsics and
extrinsics and the failed pose — never labels. The real experts (a Where2Act-style affordance model with a
reasoning VLM for position, an AnyGrasp-style model for rotation) live in :mod:`lerobot_scvla.experts`
(``learned``); this module holds the interface and simple geometric stand-ins:

* ``depth`` (:class:`DepthSurfaceExpert`): contact points on the depth surface around the failed contact
  point, with ``up = -(surface normal)`` estimated from the depth map. Position errors move the point
  (rings around the failed pixel) and keep the failed orientation; rotation errors keep the point (within
  the paper's 5-pixel box) and take the local normal; ``both`` does both.
* ``repeat`` (:class:`RepeatExpert`): the failed pose itself (a baseline: correction without feedback).
* ``learned`` (:class:`lerobot_scvla.experts.learned.LearnedExpert`): the learned position expert, the
  reasoning expert and the point-cloud rotation expert, loaded from ``--policy.expert_path``.
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, override

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla import pose as pose_lib
from lerobot_scvla.rollout_log import ExpertCall
from lerobot_scvla.schema import FailureCause

if TYPE_CHECKING:
    from lerobot_scvla.policy.configuration_scvla import SCVLAConfig
    from lerobot_scvla.policy.slow_system import SlowObservation

_GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))
ROTATION_BOX_PX = 5
"""The paper's rotation expert searches a box this many pixels around the contact point."""


@dataclass
class ExpertFeedback:
    """Candidate poses from the experts, best first.

    Attributes:
        poses: ``(n, 9)`` poses in the camera's OpenCV frame, scene units (not normalized).
        scores: ``(n,)`` confidence, higher is better.
        calls: the expert queries made (for the rollout log).
    """

    poses: NDArray[np.float64]
    scores: NDArray[np.float64]
    calls: list[ExpertCall] = field(default_factory=list)

    def __len__(self) -> int:
        return int(self.poses.shape[0])


class Expert(ABC):
    """Proposes candidate poses after a failure of a known cause."""

    name: str = "expert"

    @abstractmethod
    def propose(
        self, cause: FailureCause, obs: SlowObservation, failed_pose: NDArray[np.float64], n: int
    ) -> ExpertFeedback:
        """Up to ``n`` candidates, best first.

        Args:
            cause: the failure cause the slow system diagnosed.
            obs: what the robot sees now (images, depth, camera).
            failed_pose: the failed pose (camera frame, scene units).
            n: how many candidates (one per remaining correction).
        """


def _feedback(
    name: str, poses: list[NDArray[np.float64]], scores: list[float], start: float
) -> ExpertFeedback:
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
        self, cause: FailureCause, obs: SlowObservation, failed_pose: NDArray[np.float64], n: int
    ) -> ExpertFeedback:
        start = time.perf_counter()
        return _feedback(
            self.name, [np.asarray(failed_pose, np.float64)] * max(n, 1), [1.0] * max(n, 1), start
        )


def point_map(depth: NDArray[np.floating], intrinsics: NDArray[np.floating]) -> NDArray[np.float64]:
    """Back-projects a depth map (distance along the camera z axis) to ``(H, W, 3)`` camera-frame points."""
    k = np.asarray(intrinsics, dtype=np.float64).reshape(3, 3)
    z = np.asarray(depth, dtype=np.float64)
    h, w = z.shape
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    x = (u - k[0, 2]) * z / k[0, 0]
    y = (v - k[1, 2]) * z / k[1, 1]
    return np.stack([x, y, z], axis=-1)


def normal_map(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit surface normals ``(H, W, 3)`` from central differences, oriented towards the camera."""
    pad = np.pad(points, ((1, 1), (1, 1), (0, 0)), mode="edge")
    du = pad[1:-1, 2:] - pad[1:-1, :-2]
    dv = pad[2:, 1:-1] - pad[:-2, 1:-1]
    n = np.cross(du, dv)
    norm = np.linalg.norm(n, axis=-1, keepdims=True)
    n = np.where(norm > 1e-12, n / np.maximum(norm, 1e-12), 0.0)
    facing = np.sum(n * points, axis=-1, keepdims=True) > 0  # outward normals point back at the camera
    return np.where(facing, -n, n)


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
        self, cause: FailureCause, obs: SlowObservation, failed_pose: NDArray[np.float64], n: int
    ) -> ExpertFeedback:
        start = time.perf_counter()
        failed = np.asarray(failed_pose, dtype=np.float64)
        if obs.depth is None or obs.intrinsics is None or n <= 0:
            return RepeatExpert().propose(cause, obs, failed, n)
        depth = np.asarray(obs.depth, dtype=np.float64)
        h, w = depth.shape
        points = point_map(depth, obs.intrinsics)
        normals = normal_map(points)
        valid = np.isfinite(depth) & (depth > 0)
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
        return _feedback(self.name, [poses[i] for i in order], [scores[i] for i in order], start)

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


def make_expert(config: SCVLAConfig) -> Expert:
    """The expert ``config.expert`` names.

    Raises:
        ValueError: naming the known experts.
    """
    if config.expert == "depth":
        return DepthSurfaceExpert(radius=config.expert_radius)
    if config.expert == "repeat":
        return RepeatExpert()
    if config.expert == "learned":
        from lerobot_scvla.experts.learned import LearnedExpert

        return LearnedExpert.from_path(config.expert_path)
    raise ValueError(f"Unknown expert {config.expert!r}; known: {', '.join(EXPERTS)}.")


EXPERTS = ("depth", "repeat", "learned")
