"""The grasp expert (``--policy.experts.name=grasp``): a two-finger grasp near a given one, from depth.

AnyGrasp's role in the paper, for the keyframe tasks' parallel-jaw gripper, as a geometric expert: it sees
only the depth map and the camera intrinsics, and the keyframe the policy meant as a grasp (camera frame). It
keeps that keyframe's orientation (approach direction ``up`` and finger axis: the fingers slide along
``up x forward``) and moves its point within ``radius`` of it, in the plane across the approach, to where

* the gap between the open fingers holds observed surface (something to close on): the grasp's depth along
  the approach is set ``insertion`` past the first surface the gap meets (the deepest of
  :attr:`GraspExpert.insertions` that fits),
* the open fingers and the palm hold none (they would run into the part, or what carries it).

Candidates are ranked by their distance from the given point (the nearest graspable place first) and kept at
least ``spacing`` apart. The scene's points are the depth map's surface only (one view): space behind a
surface counts as free.

Once a part is held, :func:`pull_direction` gives the way to pull it: the outward normal of the surface it
sticks out of (the dominant normal of the depth surface a few centimetres around the grasp), as the
articulated tasks' rotation expert pulls along the surface normal.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import override

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla import pose as pose_lib
from lerobot_scvla.camera import back_project, normal_map
from lerobot_scvla.experts.base import Expert, ExpertFeedback, ExpertObservation
from lerobot_scvla.experts.geometric import RepeatExpert, expert_feedback
from lerobot_scvla.schema import FailureCause


@dataclass(frozen=True)
class GripperGeometry:
    """A parallel-jaw gripper's extents in its tool frame (m); defaults: the keyframe env's gripper.

    The tool frame: origin the tool point (between the finger pads, ``pad_depth`` inside the tips), z the
    approach (palm towards tips), x across the fingers (``forward``), y the fingers' travel.

    Attributes:
        max_half_gap: each finger's inner face from the centre line, open.
        finger_thickness: a finger's extent along y.
        finger_half_width: half a finger's (and the palm's) extent along x.
        finger_length: a finger's extent along z.
        pad_depth: how far inside the tips the tool point lies.
        palm_thickness: the palm's extent along z, behind the fingers.
    """

    max_half_gap: float = 0.04
    finger_thickness: float = 0.008
    finger_half_width: float = 0.008
    finger_length: float = 0.05
    pad_depth: float = 0.015
    palm_thickness: float = 0.02


class GraspExpert(Expert):
    """Grasps near the given one on the depth surface (see the module docstring).

    Args:
        radius: how far from the given point the grasp may move, across the approach (m).
        step: the search grid's spacing (m).
        insertions: how far past the first surface the tool point may go, deepest first (m).
        clearance: the margin kept between the part and each open finger's inner face (m).
        min_points: observed points the gap must hold.
        max_width: the widest part (along the fingers' travel) it closes on (m): a surface that fills the
            gap is not a part the fingers can wrap.
        spacing: the least distance between two returned candidates (m).
        stroke: how far :meth:`pull` pulls a held part (m).
        gripper: the gripper's extents.
    """

    name = "grasp"

    def __init__(
        self,
        radius: float = 0.12,
        step: float = 0.004,
        insertions: tuple[float, ...] = (0.008, 0.004),
        clearance: float = 0.004,
        min_points: int = 3,
        max_width: float = 0.06,
        spacing: float = 0.02,
        stroke: float = 0.06,
        gripper: GripperGeometry | None = None,
    ) -> None:
        if radius <= 0 or step <= 0:
            raise ValueError(f"The grasp expert's radius and step must be > 0, got {radius} and {step}.")
        self.radius, self.step, self.insertions = radius, step, tuple(sorted(insertions, reverse=True))
        self.clearance, self.min_points, self.spacing = clearance, min_points, spacing
        self.max_width, self.stroke = max_width, stroke
        self.gripper = gripper or GripperGeometry()

    @override
    def propose(
        self, cause: FailureCause, obs: ExpertObservation, failed_pose: NDArray[np.float64], n: int
    ) -> ExpertFeedback:
        start = time.perf_counter()
        failed = pose_lib.orthonormalize(np.asarray(failed_pose, dtype=np.float64))
        if obs.depth is None or obs.intrinsics is None or n <= 0:
            return RepeatExpert().propose(cause, obs, failed, n)
        depth = np.asarray(obs.depth, dtype=np.float64)
        points = back_project(depth, obs.intrinsics)[np.isfinite(depth) & (depth > 0)]
        rot = pose_lib.rotation_matrix(failed)  # columns: x (forward), y (finger travel), z (approach)
        local = (points - failed[pose_lib.POINT]) @ rot
        k = np.asarray(obs.intrinsics, dtype=np.float64).reshape(3, 3)
        footprint = float(np.median(points[:, 2])) / float(k[0, 0]) if len(points) else 0.0
        grasps, scores = self.search(local, n, margin=footprint)
        poses = []
        for g in grasps:
            cand = failed.copy()
            cand[pose_lib.POINT] = failed[pose_lib.POINT] + rot @ g
            poses.append(cand)
        return expert_feedback(self.name, poses, scores, start)

    def pull(self, obs: ExpertObservation, grasp: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """The pose that pulls a part held at ``grasp`` by :attr:`stroke` along :func:`pull_direction`.

        The grasp's orientation is kept; ``None`` where depth cannot give the direction.
        """
        if obs.depth is None or obs.intrinsics is None:
            return None
        direction = pull_direction(obs.depth, obs.intrinsics, grasp[pose_lib.POINT])
        if direction is None:
            return None
        out = np.asarray(grasp, dtype=np.float64).copy()
        out[pose_lib.POINT] += self.stroke * direction
        return out

    def search(
        self, local: NDArray[np.float64], n: int, margin: float = 0.0
    ) -> tuple[list[NDArray[np.float64]], list[float]]:
        """Up to ``n`` grasp points in the given grasp's tool frame and their scores (see the module).

        Args:
            local: ``(N, 3)`` observed points in the tool frame of the given grasp (its point the origin).
            n: how many.
            margin: how far the fingers and the palm are grown across the approach (m): the depth map's
                pixel footprint, so a finger cannot slip between two samples of a surface.

        Returns: the tool-frame grasp points, nearest first, and their scores (minus the distance, m).
        """
        g = self.gripper
        reach = self.radius + g.max_half_gap + g.finger_thickness + g.finger_length + g.palm_thickness
        near = local[np.all(np.abs(local) <= reach, axis=1)]
        if len(near) < self.min_points:
            return [], []
        ticks = np.arange(-self.radius, self.radius + 1e-9, self.step)
        cx, cy = (a.reshape(-1) for a in np.meshgrid(ticks, ticks, indexing="ij"))
        inside = np.hypot(cx, cy) <= self.radius
        dx = np.abs(near[None, :, 0] - cx[:, None]) <= g.finger_half_width  # (C, N)
        dy = np.abs(near[None, :, 1] - cy[:, None])
        z = np.broadcast_to(near[None, :, 2], dx.shape)
        in_gap = dx & (dy <= g.max_half_gap - self.clearance) & (np.abs(z) <= self.radius)
        counts = in_gap.sum(axis=1)
        front = np.where(in_gap, z, np.inf).min(axis=1)
        y = np.broadcast_to(near[None, :, 1], dx.shape)
        held = in_gap & (z <= (front + self.insertions[0] + g.pad_depth)[:, None])  # between the pads
        with np.errstate(invalid="ignore"):  # an empty gap: inf - inf
            y_max, y_min = np.where(held, y, -np.inf).max(axis=1), np.where(held, y, np.inf).min(axis=1)
        narrow = y_max - y_min <= self.max_width
        rel_x = near[None, :, 0] - cx[:, None]  # the part under both halves of the pads, not only an edge
        spans = (held & (rel_x < 0)).any(axis=1) & (held & (rel_x > 0)).any(axis=1)
        wide = np.abs(near[None, :, 0] - cx[:, None]) <= g.finger_half_width + margin
        outer = g.max_half_gap + g.finger_thickness + margin
        in_finger = wide & (dy >= g.max_half_gap - margin) & (dy <= outer)
        in_palm = wide & (dy <= outer)
        best_z = np.full(len(cx), np.nan)
        for insertion in self.insertions:  # deepest first: keep the first that fits
            tool = front + insertion
            tips = tool + g.pad_depth
            base = tips - g.finger_length
            fingers = in_finger & (z >= base[:, None]) & (z <= tips[:, None])
            palm = in_palm & (z >= (base - g.palm_thickness)[:, None]) & (z < base[:, None])
            free = ~(fingers.any(axis=1) | palm.any(axis=1)) & (counts >= self.min_points)
            best_z = np.where(np.isnan(best_z) & free, tool, best_z)
        graspable = (np.isfinite(best_z) & narrow & spans & inside).reshape(len(ticks), len(ticks))
        cand = self._centred(graspable, ticks, best_z.reshape(graspable.shape))
        if not len(cand):
            return [], []
        dist = np.linalg.norm(cand, axis=1)
        chosen: list[NDArray[np.float64]] = []
        scores: list[float] = []
        for k in np.argsort(dist, kind="stable"):
            if all(np.linalg.norm(cand[k] - c) >= self.spacing for c in chosen):
                chosen.append(cand[k])
                scores.append(-float(dist[k]))
                if len(chosen) >= n:
                    break
        return chosen, scores

    @staticmethod
    def _centred(
        graspable: NDArray[np.bool_], ticks: NDArray[np.float64], z: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """``(k, 3)`` grasps centred on their part: one per connected region of graspable cells.

        Where a part fits between the open fingers, the grasp can slide until a finger or the palm would
        touch it, as far either way: the region's centroid is the part's centre across the approach. The
        depth is that of the region's cell nearest the centroid.
        """
        from scipy import ndimage

        labels, count = ndimage.label(graspable)
        out = []
        for k in range(1, count + 1):
            i, j = np.nonzero(labels == k)
            x, y = float(ticks[i].mean()), float(ticks[j].mean())
            m = int(np.argmin((ticks[i] - x) ** 2 + (ticks[j] - y) ** 2))
            out.append((x, y, z[i[m], j[m]]))
        return np.asarray(out, dtype=np.float64).reshape(-1, 3)


def pull_direction(
    depth: NDArray[np.floating],
    intrinsics: NDArray[np.floating],
    point: NDArray[np.floating],
    near: float = 0.03,
    far: float = 0.06,
    min_points: int = 5,
    cone_deg: float = 15.0,
) -> NDArray[np.float64] | None:
    """The unit direction to pull a part held at ``point`` (camera frame), or ``None`` where depth cannot say.

    The outward normal of the surface the part sticks out of: the depth map's normals between ``near`` and
    ``far`` from ``point`` (the part itself and the fingers are nearer) are grouped, largest group first
    (a normal and the others within ``cone_deg``); the first group whose surface has ``point`` in front of
    it (less than ``far`` along its mean normal: a neighbouring surface the part is beside or below does
    not) gives its mean normal.

    Args:
        depth: ``(H, W)`` depth (m; 0 where nothing is seen, e.g. the robot's own gripper).
        intrinsics: ``(3, 3)`` camera matrix.
        point: the grasp point (camera frame, m).
        near: the inner radius of the surface considered (m).
        far: its outer radius (m).
        min_points: the fewest normals it decides from.
        cone_deg: the half-angle of a cluster of normals.
    """
    depth = np.asarray(depth, dtype=np.float64)
    points = back_project(depth, intrinsics)
    normals = normal_map(points)
    dist = np.linalg.norm(points - np.asarray(point, np.float64), axis=-1)
    keep = (depth > 0) & (np.linalg.norm(normals, axis=-1) > 0) & (dist > near) & (dist < far)
    n, p = normals[keep], points[keep]
    cos = np.cos(np.radians(cone_deg))
    while len(n) >= min_points:
        best = n[int(np.argmax((n @ n.T > cos).sum(axis=1)))]
        group = n @ best > cos
        if group.sum() < min_points:
            return None
        mean = n[group].mean(axis=0)
        mean /= np.linalg.norm(mean)
        if 0.0 < float((np.asarray(point, np.float64) - p[group].mean(axis=0)) @ mean) < far:
            return mean
        n, p = n[~group], p[~group]
    return None


__all__ = ["GraspExpert", "GripperGeometry", "pull_direction"]
