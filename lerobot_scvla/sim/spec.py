"""A scene as pure data: object, target part, joint start, object yaw, camera and lighting (no SAPIEN).

:func:`make_scene_spec` draws a :class:`SceneSpec` from a :class:`~lerobot_scvla.scenes.SceneKey` alone, per
the benchmark protocol (paper, Appendix "Sapien Dataset variation"):

* ``key.object_rng()``: the shape (from the split's shape ids), the target part, and the target joint's start,
  uniform between closed (``q = 0``) and half-open (``q = limit / 2``); every other part starts closed.
  ``test_b`` shares ``test``'s draw.
* ``key.view_rng()``: the object's yaw about the world z axis, the camera (4.5–5.5 object radii from the
  object centre, azimuth in [-45°, 45°] about the object's front, elevation in [30°, 60°], looking at the
  centre) and the lighting.
* ``key.action_rng("floor")``: the floor's tone (:mod:`lerobot_scvla.sim.floor`), just below the object.

The world builds exactly this; the labels and the oracle read it, so they need no simulator.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.scenes import PROCEDURAL, SceneKey
from lerobot_scvla.sim.floor import FloorSpec, make_floor
from lerobot_scvla.sim.objects import OBJECT_RADIUS, ObjectDescription, Part
from lerobot_scvla.sim.objects.base import Colour, Vec3
from lerobot_scvla.sim.objects.source import ObjectSource
from lerobot_scvla.sim.sources import object_source
from lerobot_scvla.sim.suction import DEFAULT_SUCTION, SuctionConfig

FOVY_DEG = 35.0
"""The camera's vertical field of view."""
NEAR, FAR = 0.1, 100.0
CAMERA_DISTANCE = (4.5, 5.5)
"""Camera distance from the object centre, in object radii (:data:`OBJECT_RADIUS`)."""
AZIMUTH_DEG = (-45.0, 45.0)
ELEVATION_DEG = (30.0, 60.0)
START_FRACTION = (0.0, 0.5)
"""The target joint starts at ``fraction * limit``, fraction uniform in this range (closed .. half-open)."""


@dataclass(frozen=True, eq=False)
class CameraSpec:
    """A pinhole camera in the OpenCV convention (x right, y down, z forward).

    Attributes:
        width: image width in pixels.
        height: image height in pixels.
        fovy_deg: vertical field of view.
        position: the camera centre in the world frame.
        intrinsics: ``(3, 3)`` pinhole matrix (``cx = width / 2``, ``cy = height / 2``, as SAPIEN's).
        extrinsics: ``(3, 4)`` world→camera ``[R | t]``.
    """

    width: int
    height: int
    fovy_deg: float
    position: NDArray[np.float64]
    intrinsics: NDArray[np.float64]
    extrinsics: NDArray[np.float64]

    @property
    def rotation(self) -> NDArray[np.float64]:
        """``R`` of the extrinsics: rows are the camera's x, y, z axes in the world frame."""
        return self.extrinsics[:, :3]

    def pixel_rays(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World-frame unit rays through every pixel centre, ``(H, W, 3)``, and their origin ``(3,)``."""
        v, u = np.mgrid[0 : self.height, 0 : self.width].astype(np.float64) + 0.5
        pix = np.stack([u, v, np.ones_like(u)], axis=-1)
        d_cam = pix @ np.linalg.inv(self.intrinsics).T
        d_world = d_cam @ self.rotation  # R^T d for each row vector
        return d_world / np.linalg.norm(d_world, axis=-1, keepdims=True), self.position

    def with_size(self, width: int, height: int) -> CameraSpec:
        """The same camera pose and field of view at another resolution."""
        return look_at_camera(self.position, np.zeros(3), width, height, self.fovy_deg)


def look_at_camera(
    position: NDArray[np.float64],
    target: NDArray[np.float64],
    width: int,
    height: int,
    fovy_deg: float = FOVY_DEG,
) -> CameraSpec:
    """A camera at ``position`` looking at ``target`` with the world z axis up."""
    forward = target - position
    forward = forward / np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right = right / np.linalg.norm(right)
    down = np.cross(forward, right)
    rot = np.stack([right, down, forward])  # rows: camera axes in world
    ext = np.concatenate([rot, (-rot @ position)[:, None]], axis=1)
    fy = (height / 2.0) / np.tan(np.radians(fovy_deg) / 2.0)
    k = np.array([[fy, 0.0, width / 2.0], [0.0, fy, height / 2.0], [0.0, 0.0, 1.0]])
    return CameraSpec(width, height, fovy_deg, np.asarray(position, dtype=np.float64), k, ext)


@dataclass(frozen=True)
class Lighting:
    """Ambient light plus directional lights (world frame).

    Attributes:
        ambient: ambient RGB.
        directions: unit directions the lights shine along (pointing down into the scene).
        colours: their RGB intensities.
    """

    ambient: Colour
    directions: tuple[Vec3, ...]
    colours: tuple[Colour, ...]


@dataclass(frozen=True, eq=False)
class SceneSpec:
    """Everything that defines one scene.

    Attributes:
        key: the scene's identity.
        obj: the normalized object (object frame = closed state, centred at the origin).
        target: the index of the target part in ``obj.parts``.
        qpos: every part's initial joint value (the target's between closed and half-open, others closed).
        start_fraction: the target's start as a fraction of its range.
        yaw: the object's rotation about the world z axis (radians); the object frame's origin is the world's.
        camera: the camera.
        lighting: the lights.
        floor: the floor under the object (:mod:`lerobot_scvla.sim.floor`).
        suction: the gripper's parameters (the labels use the same approach geometry as the world).
    """

    key: SceneKey
    obj: ObjectDescription
    target: int
    qpos: tuple[float, ...]
    start_fraction: float
    yaw: float
    camera: CameraSpec
    lighting: Lighting
    floor: FloorSpec
    suction: SuctionConfig = field(default=DEFAULT_SUCTION)

    @property
    def target_part(self) -> Part:
        """The part to open."""
        return self.obj.parts[self.target]

    @property
    def task(self) -> str:
        """The plain task, e.g. ``open the drawer``."""
        return self.target_part.task

    @property
    def object_rotation(self) -> NDArray[np.float64]:
        """World-from-object rotation (the yaw)."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def part_pose_world(
        self, index: int, q: float | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World-from-part ``(R, t)`` of part ``index`` at joint value ``q`` (default: its initial value)."""
        q = self.qpos[index] if q is None else q
        r_p, t_p = self.obj.parts[index].transform(q)
        r_o = self.object_rotation
        return r_o @ r_p, r_o @ t_p

    def target_normal_world(self) -> NDArray[np.float64]:
        """The target's movable face's outward normal at the initial state, world frame."""
        rot, _ = self.part_pose_world(self.target)
        return rot @ np.asarray(self.target_part.normal)

    def target_normal_camera(self) -> NDArray[np.float64]:
        """The same normal in the camera's OpenCV frame."""
        return self.camera.rotation @ self.target_normal_world()


def _lighting(rng: np.random.Generator) -> Lighting:
    ambient = float(rng.uniform(0.15, 0.45))
    tint = rng.uniform(0.9, 1.1, size=3)
    n = int(rng.integers(1, 3))
    dirs, cols = [], []
    for k in range(n):
        az = rng.uniform(-np.pi, np.pi)
        el = rng.uniform(np.radians(25), np.radians(85))
        dirs.append(
            tuple(float(x) for x in -np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)]))
        )
        strength = rng.uniform(0.5, 1.2) if k == 0 else rng.uniform(0.2, 0.5)
        cols.append(tuple(float(x) for x in np.clip(strength * rng.uniform(0.85, 1.15, size=3), 0.0, 2.0)))
    return Lighting(tuple(float(x) for x in np.clip(ambient * tint, 0, 1)), tuple(dirs), tuple(cols))


def _draw_shape_id(key: SceneKey, source: ObjectSource, orng: np.random.Generator) -> int:
    """The shape of ``key``'s scene: the first draw of its object generator."""
    ids = source.shape_ids(key.category, key.shape_split)
    return int(ids[int(orng.integers(len(ids)))])


def scene_shape_id(key: SceneKey, assets: str = PROCEDURAL, split_file: str = "") -> int:
    """The shape id :func:`make_scene_spec` gives ``key``'s object, without building the object.

    Scenes of one shape (a PartNet-Mobility object seen in several scenes) share it, so a split by shape
    keeps every scene of an object on one side.
    """
    return _draw_shape_id(key, object_source(assets, split_file), key.object_rng())


def make_scene_spec(
    key: SceneKey,
    image_size: int | tuple[int, int] = 224,
    suction: SuctionConfig | None = None,
    assets: str = PROCEDURAL,
    split_file: str = "",
) -> SceneSpec:
    """The scene ``key`` names, a function of the key and the assets (``image_size`` sets the intrinsics).

    Args:
        key: ``(category, split, seed, index)``.
        image_size: square size, or ``(width, height)``.
        suction: the gripper's parameters (default :data:`DEFAULT_SUCTION`).
        assets: ``procedural`` (the category's generator) or a folder of PartNet-Mobility objects
            (:mod:`lerobot_scvla.sim.partnet`: shape ``i`` is the category's ``i``-th object there); the
            objects come through :func:`lerobot_scvla.sim.sources.object_source`.
        split_file: with a PartNet-Mobility folder, the file listing each split's objects (``--split_file``).
    """
    width, height = (image_size, image_size) if isinstance(image_size, int) else image_size
    orng = key.object_rng()
    source = object_source(assets, split_file)
    shape_id = _draw_shape_id(key, source, orng)
    obj = source.make(key.category, shape_id)
    target = int(orng.integers(len(obj.parts)))
    frac = float(orng.uniform(*START_FRACTION))
    qpos = tuple(frac * p.joint.limit if i == target else 0.0 for i, p in enumerate(obj.parts))

    vrng = key.view_rng()
    yaw = float(vrng.uniform(-np.pi, np.pi))
    dist = float(vrng.uniform(*CAMERA_DISTANCE)) * OBJECT_RADIUS
    az = np.radians(vrng.uniform(*AZIMUTH_DEG)) + yaw  # about the object's front (+x in the object frame)
    el = np.radians(vrng.uniform(*ELEVATION_DEG))
    pos = dist * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    camera = look_at_camera(pos, np.zeros(3), width, height)
    lighting = _lighting(vrng)
    floor = make_floor(key, obj)
    return SceneSpec(key, obj, target, qpos, frac, yaw, camera, lighting, floor, suction or DEFAULT_SUCTION)
