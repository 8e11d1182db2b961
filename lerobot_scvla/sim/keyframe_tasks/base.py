"""What every keyframe task exposes: its articulation, its one task joint and a physical success condition."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.sim.keyframe_tasks.physics import pose_matrix
from lerobot_scvla.sim.rotations import axis_angle_matrix


class KeyframeTask(ABC):
    """A built task: one articulation in a scene, with one joint whose value decides success.

    Args:
        scene: the SAPIEN scene it lives in.
        articulation: the task's articulation (fixed root).
        seed: the seed it was drawn from.
        geometry: the task's ground truth (what its demonstrator reads).
    """

    name: ClassVar[str]

    def __init__(self, scene: Any, articulation: Any, seed: int, geometry: Any) -> None:
        self.scene = scene
        self.articulation = articulation
        self.seed = seed
        self.geometry = geometry

    @property
    def joint_value(self) -> float:
        """The task joint's value (rad or m)."""
        return float(self.articulation.get_qpos()[0])

    @property
    def moving_link(self) -> Any:
        """The link on the task joint (the lid, the stick)."""
        return self.articulation.get_links()[1]

    @property
    def base_matrix(self) -> NDArray[np.float64]:
        """The task object's ``(4, 4)`` world pose."""
        return pose_matrix(self.articulation.get_root_pose())

    @abstractmethod
    def success(self) -> bool:
        """Whether the task is done, read from the physical state."""

    def remove(self) -> None:
        """Removes the articulation from its scene."""
        self.scene.remove_articulation(self.articulation)


class HingedPanel:
    """A slab on a hinge (a lid, a door, a seat), for the geometry dataclasses that describe one.

    The panel's local frame: x from the hinge to the free edge, z the outer face's normal when shut. A
    subclass gives ``hinge_point`` (on the hinge line, at the panel's inner face), ``hinge_axis`` (the
    panel opens by a positive rotation about it), :attr:`rest_rotation` and :attr:`panel_thickness`.
    """

    hinge_point: NDArray[np.float64]
    hinge_axis: NDArray[np.float64]

    @property
    def rest_rotation(self) -> NDArray[np.float64]:
        """The panel frame's world rotation when shut."""
        raise NotImplementedError

    @property
    def panel_thickness(self) -> float:
        """The slab's thickness (m)."""
        raise NotImplementedError

    def panel_rotation(self, angle: float) -> NDArray[np.float64]:
        """The panel frame's world rotation at ``angle``."""
        return axis_angle_matrix(self.hinge_axis, angle) @ self.rest_rotation

    def face_point(self, angle: float, radius: float) -> NDArray[np.float64]:
        """The point on the outer face ``radius`` from the hinge, mid-width, at ``angle`` (world)."""
        return self.hinge_point + self.panel_rotation(angle) @ np.array([radius, 0.0, self.panel_thickness])

    def push_direction(self, angle: float) -> NDArray[np.float64]:
        """The outer face's inward normal at ``angle``: the direction that closes the panel (world)."""
        return self.panel_rotation(angle) @ np.array([0.0, 0.0, -1.0])


def to_world(matrix: NDArray[np.float64], point: NDArray[np.float64]) -> NDArray[np.float64]:
    """A point of a frame given by a ``(4, 4)`` matrix, in the world."""
    return matrix[:3, :3] @ np.asarray(point, float) + matrix[:3, 3]


__all__ = ["HingedPanel", "KeyframeTask", "to_world"]
