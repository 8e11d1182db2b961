"""What every keyframe task exposes: its articulation, its one task joint and a physical success condition."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.sim.keyframe_tasks.physics import pose_matrix


class KeyframeTask(ABC):
    """A built task: one articulation in a scene, with one joint whose value decides success.

    Args:
        scene: the SAPIEN scene it lives in.
        articulation: the task's articulation (fixed root).
        seed: the seed it was drawn from.
    """

    name: ClassVar[str]

    def __init__(self, scene: Any, articulation: Any, seed: int) -> None:
        self.scene = scene
        self.articulation = articulation
        self.seed = seed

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


def to_world(matrix: NDArray[np.float64], point: NDArray[np.float64]) -> NDArray[np.float64]:
    """A point of a frame given by a ``(4, 4)`` matrix, in the world."""
    return matrix[:3, :3] @ np.asarray(point, float) + matrix[:3, 3]


__all__ = ["KeyframeTask", "to_world"]
