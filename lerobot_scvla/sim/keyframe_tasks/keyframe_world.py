"""One scene of the keyframe env: the floating gripper, one task at a time, a floor and a front camera.

:class:`KeyframeWorld` keeps its Scene, gripper and camera across episodes; :meth:`KeyframeWorld.load`
replaces only the task. :meth:`KeyframeWorld.execute` runs one keyframe exactly as the scripted demonstrations
run (:class:`~.executor.KeyframeExecutor`, one keyframe at a time, never resetting): a straight-line move to
the keyframe's pose, then, if its gripper state differs, the open / close command and a settling time, then a
hold. Whatever a keyframe leaves (a move that did not arrive, a part pushed half-way, a dropped stick) stays:
the next keyframe starts from there.

:func:`demonstrator_keyframes` rebuilds a task in a private physics-only scene and returns its scripted
keyframes: privileged ground truth, for the oracle policy ``scvla_demonstrator``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.camera import DEFAULT_IMAGE_SIZE
from lerobot_scvla.sim.keyframe_tasks.base import KeyframeTask
from lerobot_scvla.sim.keyframe_tasks.codec import encode_pose
from lerobot_scvla.sim.keyframe_tasks.demonstrator import Keyframe7, demonstrate, home_pose
from lerobot_scvla.sim.keyframe_tasks.executor import TIMESTEP, KeyframeExecutor
from lerobot_scvla.sim.keyframe_tasks.gripper import MAX_HALF_GAP, FloatingGripper
from lerobot_scvla.sim.keyframe_tasks.physics import pose_matrix
from lerobot_scvla.sim.keyframe_tasks.tasks import TASK_NAMES, build_task
from lerobot_scvla.sim.keyframe_tasks.visuals import (
    BASE_COLOUR,
    GRIPPER_COLOUR,
    PART_COLOUR,
    add_articulation_visuals,
    add_floor,
    add_front_camera,
    camera_view,
    front_camera_matrices,
    look_at,
    read_depth,
    take_rgb,
)

TASK_DESCRIPTIONS = {
    "close_box": "close the box",
    "take_usb_out": "take the usb stick out of the computer",
    "close_fridge": "close the fridge",
    "toilet_seat_down": "put the toilet seat down",
    "unplug_charger": "unplug the charger",
}
"""The plain task of each keyframe task (RLBench's wording, lower case)."""


class KeyframeWorld:
    """A SAPIEN Scene with the floating gripper, a floor and a front camera, and one task at a time.

    Args:
        render: build the render system, the visuals and the camera (needs a Vulkan device); ``False`` is
            physics-only (no visuals, no image).
        image_size: the camera's square image size.

    Raises:
        lerobot_scvla.render.device.NoRenderDeviceError: in render mode, when SAPIEN finds no Vulkan device.
    """

    def __init__(self, render: bool = True, image_size: int = DEFAULT_IMAGE_SIZE) -> None:
        import sapien

        self.render_enabled = render
        self.image_size = image_size
        if render:
            from lerobot_scvla.render.device import check_render_available

            try:
                self.scene = sapien.Scene()
            except RuntimeError as exc:
                raise check_render_available(exc) from exc
        else:
            self.scene = sapien.Scene([sapien.physx.PhysxCpuSystem()])
        self.scene.set_timestep(TIMESTEP)
        self.gripper = FloatingGripper.build(self.scene, home_pose())
        self._gripper_ids = {link.entity.per_scene_id for link in self.gripper.articulation.get_links()}
        self.camera: Any = None
        self.intrinsics, self.extrinsics = front_camera_matrices(image_size)
        if render:
            from lerobot_scvla.sim.keyframe_tasks.visuals import add_visuals

            add_visuals([lk.entity for lk in self.gripper.articulation.get_links()], GRIPPER_COLOUR)
            add_floor(self.scene)
            self.camera = add_front_camera(self.scene, image_size)
        self.task: KeyframeTask | None = None
        self.owner: object | None = None
        self._executor: KeyframeExecutor | None = None

    def load(self, name: str, seed: int, owner: object | None = None) -> KeyframeTask:
        """Replaces the task with task ``name`` from ``seed``; the gripper goes home, open, at rest.

        Args:
            name: one of :data:`~.tasks.TASK_NAMES`.
            seed: the task's seed.
            owner: who loaded it (an env checks it still owns the world before stepping).
        """
        if self.task is not None:
            self.task.remove()
            self.task = None
        task = build_task(name, self.scene, seed)
        self.intrinsics, self.extrinsics = front_camera_matrices(self.image_size, name)  # = SAPIEN's (tested)
        if self.render_enabled:
            add_articulation_visuals(task.articulation, BASE_COLOUR, PART_COLOUR)
            self.camera.set_local_pose(look_at(*camera_view(name)))
        self.gripper.reset(home_pose(), open_gripper=True)
        self.task, self.owner = task, owner
        self._executor = KeyframeExecutor(self.gripper, task)
        return task

    def _loaded(self) -> tuple[KeyframeTask, KeyframeExecutor]:
        if self.task is None or self._executor is None:
            raise RuntimeError("No task is loaded: call KeyframeWorld.load(name, seed) first.")
        return self.task, self._executor

    def execute(self, keyframe: Keyframe7) -> bool:
        """Runs one keyframe from the current state; returns whether the move arrived (5 mm, 5 degrees)."""
        _, executor = self._loaded()
        executor.run([keyframe], reset=False)
        return bool(executor.trajectory.arrived[-1])

    def success(self) -> bool:
        """The loaded task's success, read from the physical state now."""
        task, _ = self._loaded()
        return task.success()

    @property
    def joint_value(self) -> float:
        """The loaded task's joint (rad or m)."""
        task, _ = self._loaded()
        return task.joint_value

    def state(self, frame: str = "camera") -> NDArray[np.float32]:
        """``(10,)``: the tool pose now (in ``frame``) and the finger opening (0 shut .. 1 fully open)."""
        m = pose_matrix(self.gripper.tool_pose)
        opening = self.gripper.finger_gap / (2.0 * MAX_HALF_GAP)
        return encode_pose(m[:3, 3], m[:3, :3], opening, frame, self.extrinsics)

    def render(self) -> NDArray[np.uint8]:
        """The front camera's view now (``(H, W, 3)`` uint8; black in a physics-only world)."""
        if not self.render_enabled:
            return np.zeros((self.image_size, self.image_size, 3), dtype=np.uint8)
        return take_rgb(self.scene, self.camera)

    def render_views(self) -> tuple[NDArray[np.uint8], NDArray[np.float32]]:
        """The front camera's colour ``(H, W, 3)`` and depth ``(H, W, 1)`` (m) now, from one picture.

        The gripper's own pixels read depth 0 (masked out, as a real robot does by its kinematics), so a
        depth expert sees the scene and not the fingers. A physics-only world gives black and zeros.
        """
        if not self.render_enabled:
            size = (self.image_size, self.image_size)
            return np.zeros((*size, 3), dtype=np.uint8), np.zeros((*size, 1), dtype=np.float32)
        rgb = take_rgb(self.scene, self.camera)
        return rgb, read_depth(self.camera, self._gripper_ids)


_WORLDS: dict[tuple[int, int], KeyframeWorld] = {}


def get_keyframe_world(slot: int = 0, image_size: int = DEFAULT_IMAGE_SIZE) -> KeyframeWorld:
    """The process-wide render :class:`KeyframeWorld` of sub-env slot ``slot``, created on first use.

    Sub-env ``i`` of every task group uses slot ``i``: the groups are evaluated one after the other, so a
    vector env of ``n`` sub-envs needs ``n`` Scenes, whatever the number of tasks.
    """
    key = (slot, image_size)
    if key not in _WORLDS:
        _WORLDS[key] = KeyframeWorld(render=True, image_size=image_size)
    return _WORLDS[key]


_PRIVATE: dict[str, Any] = {}


def demonstrator_keyframes(name: str, seed: int) -> list[Keyframe7]:
    """The scripted keyframes of task ``name`` from ``seed``, built in a private physics-only scene.

    Privileged: it reads the task's ground-truth geometry (the oracle behind ``scvla_demonstrator``).
    """
    import sapien

    if "scene" not in _PRIVATE:
        scene = sapien.Scene([sapien.physx.PhysxCpuSystem()])
        scene.set_timestep(TIMESTEP)
        _PRIVATE["scene"] = scene
    task = build_task(name, _PRIVATE["scene"], seed)
    try:
        return demonstrate(task)
    finally:
        task.remove()


def task_index(name: str) -> int:
    """The index of task ``name`` in :data:`~.tasks.TASK_NAMES` (the env's ``keyframe.task`` value)."""
    return TASK_NAMES.index(name)


__all__ = [
    "TASK_DESCRIPTIONS",
    "KeyframeWorld",
    "demonstrator_keyframes",
    "get_keyframe_world",
    "task_index",
]
