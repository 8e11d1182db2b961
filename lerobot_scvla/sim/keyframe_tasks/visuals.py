"""What the keyframe env's camera sees: visual boxes mirroring the collision boxes, a floor, a front camera.

The tasks and the gripper are built collision-only (:mod:`~.physics`), so they also run in physics-only
scenes. In a render scene, :func:`add_visuals` gives every link a render body with one visual box per
collision box (same size, same local pose), so what is seen is exactly what collides. The floor is visual only
(the task objects have fixed roots and stand on ``z = 0``; nothing falls), and the camera is fixed: one front
view per task, from the gripper's side, high and to its right (:data:`TASK_VIEWS` names the exceptions).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.sim.rotations import quat_from_matrix

CAMERA_EYE = (0.05, -0.55, 1.0)
"""The front camera's position (world, m): on the gripper's side of the objects, to its right, high."""

CAMERA_TARGET = (0.27, 0.0, 0.12)
"""The point the front camera looks at (world, m): the middle of where the tasks place their objects."""

TASK_VIEWS: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "take_usb_out": ((0.9, -0.35, 0.9), (0.22, 0.0, 0.15)),
}
"""``task -> (eye, target)`` where the default view hides the task's part: the USB port faces away from
the gripper (its axis within 90 degrees of world +x), so its camera looks from the far side."""

CAMERA_FOVY_DEG = 45.0
"""The front camera's vertical field of view."""

FLOOR_COLOUR = (0.62, 0.58, 0.52)
GRIPPER_COLOUR = (0.25, 0.25, 0.28)
BASE_COLOUR = (0.72, 0.56, 0.38)
"""The task object's fixed part (box, tower, cabinet, bowl, wall)."""
PART_COLOUR = (0.2, 0.45, 0.8)
"""The task's moving part (lid, stick, door, seat, charger)."""

_FLOOR_HALF = 3.0
_FLOOR_THICKNESS = 0.01
_AMBIENT = (0.35, 0.35, 0.35)
_LIGHTS = (((-0.3, 0.4, -1.0), (0.7, 0.7, 0.7)), ((0.5, -0.6, -0.6), (0.3, 0.3, 0.3)))


def add_visuals(entities: Iterable[Any], colour: Sequence[float]) -> None:
    """Adds to every entity a render body of visual boxes, one per collision box, in ``colour``.

    Raises:
        TypeError: for a collision shape that is not a box (the keyframe tasks build only boxes).
    """
    import sapien

    material = sapien.render.RenderMaterial(base_color=[*colour, 1.0], roughness=0.7)
    for entity in entities:
        body = entity.find_component_by_type(sapien.physx.PhysxRigidBaseComponent)
        render = sapien.render.RenderBodyComponent()
        for shape in body.collision_shapes:
            if not isinstance(shape, sapien.physx.PhysxCollisionShapeBox):
                raise TypeError(f"Only box collisions get visuals; got {type(shape).__name__}.")
            box = sapien.render.RenderShapeBox(shape.half_size, material)
            box.local_pose = shape.local_pose
            render.attach(box)
        entity.add_component(render)


def add_articulation_visuals(articulation: Any, base: Sequence[float], parts: Sequence[float]) -> None:
    """Visual boxes for an articulation: its root link in ``base``, every other link in ``parts``."""
    links = list(articulation.get_links())
    add_visuals([links[0].entity], base)
    add_visuals([lk.entity for lk in links[1:]], parts)


def add_floor(scene: Any) -> Any:
    """A visual-only floor whose top is ``z = 0`` (nothing collides with it); returns its entity."""
    import sapien

    entity = sapien.Entity()
    entity.name = "floor"
    render = sapien.render.RenderBodyComponent()
    material = sapien.render.RenderMaterial(base_color=[*FLOOR_COLOUR, 1.0], roughness=0.9)
    box = sapien.render.RenderShapeBox([_FLOOR_HALF, _FLOOR_HALF, _FLOOR_THICKNESS / 2], material)
    box.local_pose = sapien.Pose([0.0, 0.0, -_FLOOR_THICKNESS / 2])
    render.attach(box)
    entity.add_component(render)
    scene.add_entity(entity)
    return entity


def look_at(eye: Sequence[float], target: Sequence[float]) -> Any:
    """The SAPIEN camera pose (x forward, y left, z up) at ``eye`` looking at ``target``."""
    import sapien

    forward = np.asarray(target, float) - np.asarray(eye, float)
    forward /= np.linalg.norm(forward)
    left = np.cross([0.0, 0.0, 1.0], forward)
    left /= np.linalg.norm(left)
    up = np.cross(forward, left)
    return sapien.Pose(np.asarray(eye, float), quat_from_matrix(np.stack([forward, left, up], axis=1)))


def camera_view(task: str | None = None) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """The front camera's ``(eye, target)`` for ``task``: :data:`TASK_VIEWS`, else the default view."""
    return TASK_VIEWS.get(task or "", (CAMERA_EYE, CAMERA_TARGET))


def add_front_camera(scene: Any, image_size: int) -> Any:
    """The front camera (square ``image_size``, default view) and the scene's lights; returns the camera."""
    camera = scene.add_camera("front", image_size, image_size, np.radians(CAMERA_FOVY_DEG), 0.05, 10.0)
    camera.set_local_pose(look_at(*camera_view()))
    scene.set_ambient_light(list(_AMBIENT))
    for direction, colour in _LIGHTS:
        scene.add_directional_light(list(direction), list(colour))
    return camera


def camera_matrices(camera: Any) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """``(intrinsics (3, 3), extrinsics (3, 4))`` of a SAPIEN camera, OpenCV convention (world→camera)."""
    intrinsics = np.asarray(camera.get_intrinsic_matrix(), dtype=np.float32)
    extrinsics = np.asarray(camera.get_extrinsic_matrix(), dtype=np.float32)[:3, :4]
    return intrinsics, extrinsics


def front_camera_matrices(
    image_size: int, task: str | None = None
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """``(intrinsics, extrinsics)`` of ``task``'s front view (OpenCV), computed without SAPIEN."""
    pose = look_at(*camera_view(task)).to_transformation_matrix()
    forward, left, up = pose[:3, 0], pose[:3, 1], pose[:3, 2]
    rot = np.stack([-left, -up, forward])  # OpenCV rows: right, down, forward
    extrinsics = np.concatenate([rot, -(rot @ pose[:3, 3])[:, None]], axis=1)
    f = (image_size / 2.0) / np.tan(np.radians(CAMERA_FOVY_DEG) / 2.0)
    intrinsics = np.array([[f, 0.0, image_size / 2.0], [0.0, f, image_size / 2.0], [0.0, 0.0, 1.0]])
    return intrinsics.astype(np.float32), extrinsics.astype(np.float32)


def take_rgb(scene: Any, camera: Any) -> NDArray[np.uint8]:
    """The camera's current ``(H, W, 3)`` uint8 colour image."""
    scene.update_render()
    camera.take_picture()
    rgba = camera.get_picture("Color")
    return (np.clip(rgba[..., :3], 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def read_depth(camera: Any, exclude: set[int] | None = None) -> NDArray[np.float32]:
    """The ``(H, W, 1)`` depth of the camera's last picture (:func:`take_rgb` takes it); 0: nothing hit.

    Depth is metres along the optical axis (the OpenCV z of :func:`front_camera_matrices`).

    Args:
        camera: the camera, after ``take_picture``.
        exclude: per-scene entity ids whose pixels read 0 (the robot's own gripper: a real robot masks
            itself out of its depth by its kinematics).
    """
    position = camera.get_picture("Position")
    depth = np.where(position[..., 3] < 1.0, -position[..., 2], 0.0).astype(np.float32)
    if exclude:
        ids = camera.get_picture("Segmentation")[..., 1].astype(np.int64)
        depth[np.isin(ids, sorted(exclude))] = 0.0
    return depth[..., None]


__all__ = [
    "BASE_COLOUR",
    "CAMERA_EYE",
    "CAMERA_FOVY_DEG",
    "CAMERA_TARGET",
    "FLOOR_COLOUR",
    "GRIPPER_COLOUR",
    "PART_COLOUR",
    "TASK_VIEWS",
    "add_articulation_visuals",
    "add_floor",
    "add_front_camera",
    "add_visuals",
    "camera_view",
    "camera_matrices",
    "front_camera_matrices",
    "look_at",
    "read_depth",
    "take_rgb",
]
