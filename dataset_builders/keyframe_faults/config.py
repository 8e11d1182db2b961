"""The config of ``scvla-build-keyframe-faults`` (draccus)."""

from __future__ import annotations

from dataclasses import dataclass

from dataset_builders.keyframe_demos.config import KeyframeTaskShardsConfig
from lerobot_scvla.sim.keyframe_tasks.faults import (
    POSITION_OFFSET,
    ROTATION_OFFSET,
    FaultSizes,
    KeyframeFault,
)

DEFAULT_REPO_ID = "local/scvla_keyframe_faults"

MAX_DRAWS = 10
"""Draws per (keyframe, fault) that fit the stable failure ids."""


@dataclass
class BuildKeyframeFaultsConfig(KeyframeTaskShardsConfig):
    """``scvla-build-keyframe-faults``: every keyframe of every demonstration, clean and with each fault.

    The flags are :class:`~dataset_builders.keyframe_demos.config.KeyframeTaskShardsConfig`'s (which tasks,
    seeds, images, output, shards) and:

    Attributes:
        faults: comma-separated faults to apply to every keyframe (``position``, ``rotation``, ``gripper``;
            :mod:`lerobot_scvla.sim.keyframe_tasks.faults`).
        draws: faulty versions of each (keyframe, fault), each drawn from its own stable seed.
        position_offset: a position fault's distance range (m), ``[min,max]``; the default is sized to miss a
            1.5-5 cm part, a wider one (e.g. ``[0.02,0.15]``) to the fast system's own keyframe errors.
        rotation_offset: a rotation fault's angle range (degrees), ``[min,max]``.
    """

    episodes_per_task: int = 20
    episodes_per_shard: int = 5
    repo_id: str = DEFAULT_REPO_ID
    faults: str = "position,rotation,gripper"
    draws: int = 1
    position_offset: tuple[float, float] = POSITION_OFFSET
    rotation_offset: tuple[float, float] = ROTATION_OFFSET

    def __post_init__(self) -> None:
        super().__post_init__()
        self.fault_kinds  # noqa: B018  (validates --faults)
        self.fault_sizes  # noqa: B018  (validates the ranges)
        if not 1 <= self.draws <= MAX_DRAWS:
            raise ValueError(f"--draws must be in 1..{MAX_DRAWS}, got {self.draws}.")

    @property
    def fault_sizes(self) -> FaultSizes:
        """The drawn faults' ranges.

        Raises:
            ValueError: for a range that is not ``0 <= min <= max``.
        """
        try:
            return FaultSizes(tuple(self.position_offset), tuple(self.rotation_offset))
        except ValueError as err:
            raise ValueError(f"--position_offset / --rotation_offset: {err}") from None

    @property
    def fault_kinds(self) -> list[KeyframeFault]:
        """The faults ``--faults`` names, in :class:`KeyframeFault` order.

        Raises:
            ValueError: for an unknown fault name.
        """
        names = [f.strip() for f in self.faults.split(",") if f.strip()]
        known = [f.value for f in KeyframeFault]
        unknown = [f for f in names if f not in known]
        if unknown or not names:
            raise ValueError(f"--faults: unknown {unknown or self.faults!r}; use any of {', '.join(known)}.")
        return [f for f in KeyframeFault if f.value in names]
