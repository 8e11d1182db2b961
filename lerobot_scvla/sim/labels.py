"""Ground truth for any pose, from the generator's geometry (no simulation).

A pose is labelled the way the world executes it: the gripper approaches along its z-axis (``up``) from
``approach_backoff`` behind the contact point, and its *contact* is the first surface that ray meets (so a
point slightly off the surface still counts where the gripper would really touch).

* **position error**: the contact is not on the target part's affordance region (nothing touched, the static
  body, another part, or the target outside its region, e.g. in the hinge strip);
* **rotation error**: :func:`lerobot_scvla.pose.is_rotation_error` with the movable plane's normal
  (the angle between ``up`` and ``-normal`` exceeds 30°);
* **cause** of a failed attempt: :meth:`FailureCause.from_errors` (``other`` = right region within 30° and
  still failed).

Also the privileged helpers the dataset builders need: contact points sampled on the region with their
normals (world and camera frames), visibility from the camera, and per-pixel region / part masks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lerobot_scvla.pose import (
    POINT,
    UP,
    angle_deg,
    camera_to_world,
    is_stop,
    orthonormalize,
    project_point,
    rotation_error_deg,
)
from lerobot_scvla.pose import (
    ROTATION_ERROR_THRESHOLD_DEG as ROTATION_THRESHOLD_DEG,
)
from lerobot_scvla.schema import FailureCause
from lerobot_scvla.sim.geometry import BASE_LINK, NO_LINK, RayHits, posed_geometry, raycast
from lerobot_scvla.sim.spec import SceneSpec

NORMAL_TOLERANCE = 2e-3
"""A contact lies on a region rectangle if it is within this distance of its plane (scene units)."""

__all__ = [
    "BASE_LINK",
    "NO_LINK",
    "ROTATION_THRESHOLD_DEG",
    "PoseLabel",
    "PoseLabels",
    "RegionRect",
    "affordance_mask",
    "approach_hits",
    "failure_cause",
    "in_region",
    "label_pose",
    "label_poses",
    "link_mask",
    "region_rects",
    "sample_contacts",
    "scene_raycast",
    "sample_contacts_camera",
    "target_normal",
    "visible",
]


@dataclass(frozen=True)
class RegionRect:
    """A piece of the affordance region in the world frame at the scene's initial state.

    Attributes:
        center: ``(3,)``.
        normal: ``(3,)`` outward unit normal.
        axis_u: ``(3,)`` unit in-plane axis.
        axis_v: ``(3,)`` the other in-plane axis.
        half_u: half extent along ``axis_u``.
        half_v: half extent along ``axis_v``.
    """

    center: NDArray[np.float64]
    normal: NDArray[np.float64]
    axis_u: NDArray[np.float64]
    axis_v: NDArray[np.float64]
    half_u: float
    half_v: float

    @property
    def area(self) -> float:
        """The rectangle's area."""
        return 4.0 * self.half_u * self.half_v


def region_rects(spec: SceneSpec) -> list[RegionRect]:
    """The target's affordance region, world frame, at the initial joint configuration."""
    rot, t = spec.part_pose_world(spec.target)
    out = []
    for r in spec.target_part.region:
        out.append(
            RegionRect(
                center=rot @ np.asarray(r.center) + t,
                normal=rot @ np.asarray(r.normal),
                axis_u=rot @ np.asarray(r.axis_u),
                axis_v=rot @ r.axis_v,
                half_u=r.half_u,
                half_v=r.half_v,
            )
        )
    return out


def target_normal(spec: SceneSpec, frame: str = "camera") -> NDArray[np.float64]:
    """The movable plane's outward normal, ``frame`` = ``camera`` (OpenCV) or ``world``."""
    if frame == "world":
        return spec.target_normal_world()
    if frame == "camera":
        return spec.target_normal_camera()
    raise ValueError(f"frame must be 'camera' or 'world', got {frame!r}.")


def in_region(
    spec: SceneSpec, points_world: ArrayLike, tolerance: float = NORMAL_TOLERANCE
) -> NDArray[np.bool_]:
    """Whether world points lie on the target's affordance region (within ``tolerance`` of its plane)."""
    p = np.atleast_2d(np.asarray(points_world, dtype=np.float64))
    out = np.zeros(p.shape[0], dtype=bool)
    for r in region_rects(spec):
        d = p - r.center
        out |= (
            (np.abs(d @ r.normal) <= tolerance)
            & (np.abs(d @ r.axis_u) <= r.half_u + 1e-9)
            & (np.abs(d @ r.axis_v) <= r.half_v + 1e-9)
        )
    return np.where(np.isfinite(p).all(axis=1), out, False)


def approach_hits(spec: SceneSpec, poses_world: ArrayLike) -> RayHits:
    """Where the gripper's approach along ``up`` first touches the scene, for world-frame poses ``(N, 9)``.

    The floor stops the ray like the object does; a floor contact has ``link == NO_LINK`` (nothing movable).
    """
    pw = np.atleast_2d(np.asarray(poses_world, dtype=np.float64))
    s = spec.suction
    origins = pw[:, POINT] - s.approach_backoff * pw[:, UP]
    return scene_raycast(spec, origins, pw[:, UP], s.approach_backoff + s.approach_overshoot)


def scene_raycast(
    spec: SceneSpec, origins: ArrayLike, directions: ArrayLike, max_distance: ArrayLike = np.inf
) -> RayHits:
    """First hits of world-frame rays on the object at its initial state or on the floor.

    :func:`lerobot_scvla.sim.geometry.raycast` over the object, with the floor's plane in front of what lies
    beyond it: a floor hit has ``link == NO_LINK`` and a finite distance (PhysX's scene query in the world
    sees the same).
    """
    d = np.atleast_2d(np.asarray(directions, dtype=np.float64))
    o = np.broadcast_to(np.asarray(origins, dtype=np.float64), d.shape)
    reach = np.broadcast_to(np.asarray(max_distance, dtype=np.float64), (d.shape[0],))
    hits = raycast(posed_geometry(spec), o, d, reach)
    on_floor = spec.floor.ray_distance(o, d)
    floor = (on_floor < hits.distance) & (on_floor <= reach)
    if not floor.any():
        return hits
    up = np.where(o[:, 2:] >= spec.floor.height, 1.0, -1.0) * np.array([0.0, 0.0, 1.0])  # top or underside
    return RayHits(
        distance=np.where(floor, on_floor, hits.distance),
        point=np.where(floor[:, None], o + np.where(floor, on_floor, 0.0)[:, None] * d, hits.point),
        normal=np.where(floor[:, None], up, hits.normal),
        link=np.where(floor, NO_LINK, hits.link),
    )


@dataclass(frozen=True)
class PoseLabels:
    """Labels of a batch of N poses.

    Attributes:
        position_error: ``(N,)`` the contact is not on the target's affordance region.
        rotation_error: ``(N,)`` ``up`` is more than 30° from ``-normal``.
        rotation_error_deg: ``(N,)`` that angle.
        touched: ``(N,)`` the link the approach touches first: a part index, :data:`BASE_LINK` or
            :data:`NO_LINK`.
        contact_world: ``(N, 3)`` the contact points (NaN when nothing is touched).
        sealed: ``(N,)`` the suction cup would seal (within the seal angle of the touched face's normal).
    """

    position_error: NDArray[np.bool_]
    rotation_error: NDArray[np.bool_]
    rotation_error_deg: NDArray[np.float64]
    touched: NDArray[np.int64]
    contact_world: NDArray[np.float64]
    sealed: NDArray[np.bool_]

    def __len__(self) -> int:
        return int(self.position_error.shape[0])

    @property
    def expected_success(self) -> NDArray[np.bool_]:
        """The geometric prediction of success: on the region and sealed (the physics decides for real)."""
        return ~self.position_error & self.sealed

    def cause(self, success: ArrayLike) -> NDArray[np.int64]:
        """Per pose, the :class:`FailureCause` value given whether the attempt succeeded."""
        ok = np.asarray(success, dtype=bool)
        pos, rot = self.position_error, self.rotation_error
        cause = np.where(
            pos & rot,
            FailureCause.BOTH,
            np.where(pos, FailureCause.POSITION, np.where(rot, FailureCause.ROTATION, FailureCause.OTHER)),
        )
        return np.where(ok, FailureCause.NONE, cause).astype(np.int64)

    def __getitem__(self, i: int) -> PoseLabel:
        return PoseLabel(
            position_error=bool(self.position_error[i]),
            rotation_error=bool(self.rotation_error[i]),
            rotation_error_deg=float(self.rotation_error_deg[i]),
            touched=int(self.touched[i]),
            contact_world=self.contact_world[i].copy(),
            sealed=bool(self.sealed[i]),
        )


@dataclass(frozen=True)
class PoseLabel:
    """Labels of one pose; see :class:`PoseLabels`."""

    position_error: bool
    rotation_error: bool
    rotation_error_deg: float
    touched: int
    contact_world: NDArray[np.float64]
    sealed: bool

    @property
    def expected_success(self) -> bool:
        """On the region and sealed."""
        return not self.position_error and self.sealed

    def cause(self, success: bool) -> FailureCause:
        """The failure cause (``NONE`` if ``success``)."""
        if success:
            return FailureCause.NONE
        return FailureCause.from_errors(self.position_error, self.rotation_error)


def label_poses(spec: SceneSpec, poses_cam: ArrayLike) -> PoseLabels:
    """Labels ``(N, 9)`` camera-frame (OpenCV) poses; each is orthonormalized first.

    Raises:
        ValueError: if a pose is the stop action (it is not an attempt).
    """
    pc = np.atleast_2d(np.asarray(poses_cam, dtype=np.float64))
    if np.any(is_stop(pc)):
        raise ValueError("The stop pose is not an attempt and has no labels.")
    pc = orthonormalize(pc)
    pw = camera_to_world(pc, spec.camera.extrinsics)
    hits = approach_hits(spec, pw)
    on_target = hits.link == spec.target
    region = on_target & in_region(spec, hits.point)
    seal = hits.hit & (angle_deg(pw[:, UP], -hits.normal) <= spec.suction.seal_angle_deg)
    rot_deg = np.atleast_1d(rotation_error_deg(pc, spec.target_normal_camera()))
    return PoseLabels(
        position_error=~region,
        rotation_error=rot_deg > ROTATION_THRESHOLD_DEG,
        rotation_error_deg=rot_deg,
        touched=hits.link,
        contact_world=hits.point,
        sealed=np.asarray(seal, dtype=bool),
    )


def label_pose(spec: SceneSpec, pose_cam: ArrayLike) -> PoseLabel:
    """Labels one camera-frame pose (9 floats); see :func:`label_poses`."""
    return label_poses(spec, np.asarray(pose_cam, dtype=np.float64)[None])[0]


def failure_cause(spec: SceneSpec, pose_cam: ArrayLike, success: bool) -> FailureCause:
    """The cause of an attempt with ``pose_cam`` (``NONE`` when it succeeded)."""
    return label_pose(spec, pose_cam).cause(success)


def visible(spec: SceneSpec, points_world: ArrayLike, tolerance: float = 2e-3) -> NDArray[np.bool_]:
    """Whether world surface points are seen by the camera (inside the image and not occluded)."""
    p = np.atleast_2d(np.asarray(points_world, dtype=np.float64))
    cam = spec.camera
    p_cam = p @ cam.rotation.T + cam.extrinsics[:, 3]
    uv = project_point(p_cam, cam.intrinsics)
    inside = (
        (p_cam[:, 2] > 0)
        & (uv[:, 0] >= 0)
        & (uv[:, 0] < cam.width)
        & (uv[:, 1] >= 0)
        & (uv[:, 1] < cam.height)
    )
    vec = p - cam.position
    dist = np.linalg.norm(vec, axis=1)
    hits = raycast(posed_geometry(spec), cam.position, vec / dist[:, None], dist + 1.0)
    return inside & (hits.distance >= dist - tolerance)


def sample_contacts(
    spec: SceneSpec,
    rng: np.random.Generator,
    n: int = 1,
    inset: float = 0.1,
    visible_only: bool = True,
    candidates: int = 64,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Contact points on the target's affordance region, with the movable plane's normal there (world frame).

    Points are drawn uniformly by area, away from the rectangles' edges by ``inset`` of their half extents,
    and kept only if the approach along ``-normal`` really touches the region there (a handle's standoff
    or a neighbour can get in the way). With ``visible_only``, points the camera does not see are dropped
    unless none is seen.

    Returns:
        ``(points, normals)``, each ``(n, 3)``.
    """
    rects = region_rects(spec)
    if not rects:
        raise ValueError(f"{spec.obj.category} shape {spec.obj.shape_id}: the target has an empty region.")
    areas = np.array([r.area for r in rects])
    m = max(candidates, 4 * n)
    idx = rng.choice(len(rects), size=m, p=areas / areas.sum())
    su = rng.uniform(-1.0, 1.0, size=m) * (1.0 - inset)
    sv = rng.uniform(-1.0, 1.0, size=m) * (1.0 - inset)
    pts = np.array(
        [
            rects[i].center + a * rects[i].half_u * rects[i].axis_u + b * rects[i].half_v * rects[i].axis_v
            for i, a, b in zip(idx, su, sv, strict=True)
        ]
    )
    nrm = np.array([rects[i].normal for i in idx])
    poses = np.concatenate([pts, -nrm, np.zeros_like(pts)], axis=1)
    hits = approach_hits(spec, poses)
    ok = (hits.link == spec.target) & in_region(spec, hits.point)
    if ok.any():
        pts, nrm = np.where(ok[:, None], hits.point, pts)[ok], nrm[ok]
    if visible_only:
        vis = visible(spec, pts)
        if vis.any():
            pts, nrm = pts[vis], nrm[vis]
    pick = rng.choice(len(pts), size=n, replace=len(pts) < n)
    return pts[pick], nrm[pick]


def sample_contacts_camera(
    spec: SceneSpec, rng: np.random.Generator, n: int = 1, inset: float = 0.1, visible_only: bool = True
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`sample_contacts` in the camera's OpenCV frame."""
    pts, nrm = sample_contacts(spec, rng, n, inset, visible_only)
    rot, t = spec.camera.rotation, spec.camera.extrinsics[:, 3]
    return pts @ rot.T + t, nrm @ rot.T


def _pixel_hits(spec: SceneSpec) -> RayHits:
    dirs, origin = spec.camera.pixel_rays()
    return raycast(posed_geometry(spec), origin, dirs.reshape(-1, 3))


def link_mask(spec: SceneSpec) -> NDArray[np.int64]:
    """``(H, W)`` link index seen at each pixel: a part index, :data:`BASE_LINK`, or :data:`NO_LINK`."""
    cam = spec.camera
    return _pixel_hits(spec).link.reshape(cam.height, cam.width)


def affordance_mask(spec: SceneSpec) -> NDArray[np.bool_]:
    """``(H, W)`` pixels whose visible surface point lies on the target's affordance region."""
    cam = spec.camera
    hits = _pixel_hits(spec)
    ok = (hits.link == spec.target) & in_region(spec, hits.point)
    return ok.reshape(cam.height, cam.width)
