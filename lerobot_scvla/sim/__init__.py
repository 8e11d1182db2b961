"""SAPIEN 3 simulation of the benchmark: procedural articulated objects, ground-truth labels, an oracle.

* :mod:`lerobot_scvla.sim.objects`: parametric generators of all 30 categories (one module each).
* :mod:`lerobot_scvla.sim.partnet`: PartNet-Mobility objects from a local folder, as the same descriptions.
* :mod:`lerobot_scvla.sim.sources`: the object source a scene's ``assets`` flag names (procedural or a
  PartNet-Mobility folder), an :class:`~lerobot_scvla.sim.objects.source.ObjectSource`.
* :mod:`lerobot_scvla.sim.suction`: the suction gripper's parameters.
* :mod:`lerobot_scvla.sim.rotations`: rotation and frame helpers (Rodrigues, URDF rpy, quaternions).
* :mod:`lerobot_scvla.sim.spec`: a scene as pure data, drawn from a :class:`~lerobot_scvla.scenes.SceneKey`.
* :mod:`lerobot_scvla.sim.labels`: position / rotation error, failure cause, privileged helpers (no SAPIEN).
* :mod:`lerobot_scvla.sim.oracle`: scripted poses from the ground truth.
* :mod:`lerobot_scvla.sim.world`: :class:`SapienWorld`, one SAPIEN Scene per process (imports SAPIEN lazily).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from lerobot_scvla.sim.objects import PROCEDURAL_CATEGORIES, make_object, shape_ids
from lerobot_scvla.sim.spec import CameraSpec, Lighting, SceneSpec, make_scene_spec
from lerobot_scvla.sim.suction import DEFAULT_SUCTION, SuctionConfig

if TYPE_CHECKING:
    from lerobot_scvla.sim.world import AttemptResult, Observation, SapienWorld, get_world

_LAZY = {"SapienWorld", "AttemptResult", "Observation", "get_world"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        from lerobot_scvla.sim import world

        return getattr(world, name)
    raise AttributeError(f"module 'lerobot_scvla.sim' has no attribute {name!r}")


__all__ = [
    "DEFAULT_SUCTION",
    "PROCEDURAL_CATEGORIES",
    "AttemptResult",
    "CameraSpec",
    "Lighting",
    "Observation",
    "SapienWorld",
    "SceneSpec",
    "SuctionConfig",
    "get_world",
    "make_object",
    "make_scene_spec",
    "shape_ids",
]
