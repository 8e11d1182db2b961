"""``ExpertsConfig``: which experts the slow system asks and what they read (``--policy.experts.*``)."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot_scvla import keys

EXPERTS = ("depth", "repeat", "learned", "grasp")
"""The names :func:`lerobot_scvla.experts.factory.make_expert` knows (``--policy.experts.name``)."""

METRES_PER_DEPTH_UNIT: dict[str, float] = {"m": 1.0, "mm": 1e-3}
"""What one unit of loaded depth is in metres (``--policy.experts.depth_unit``)."""
DEPTH_UNITS = tuple(METRES_PER_DEPTH_UNIT)


@dataclass
class ExpertsConfig:
    """The slow system's candidate generator and the observation keys it reads.

    Attributes:
        name: the expert, one of :data:`EXPERTS`: ``depth`` (the geometric depth-surface stand-in), ``repeat``
            (the failed pose again) or ``learned`` (the learned position expert, the reasoning expert and the
            point-cloud rotation expert, from ``path``) or ``grasp`` (a two-finger grasp near the given one,
            from depth: the keyframe tasks' Fast-then-Experts row, :mod:`lerobot_scvla.experts.grasp`).
        radius: ring spacing of the depth expert's candidate contact points, as a fraction of the image width.
        grasp_radius: how far (m) the ``grasp`` expert may move a grasp across its approach.
        path: the ``learned`` expert's folder (a position-expert checkpoint, optionally with
            ``experts.json``; :mod:`lerobot_scvla.experts.learned`).
        depth_key: the depth image the experts read.
        depth_unit: unit of the loaded depth, ``m`` (``--dataset.depth_output_unit=m``) or ``mm`` (LeRobot's
            default).
        intrinsics_key: the 3x3 camera matrix the experts read.
    """

    name: str = "depth"
    radius: float = 0.06
    grasp_radius: float = 0.12
    path: str = ""
    depth_key: str = keys.DEPTH
    depth_unit: str = "m"
    intrinsics_key: str = keys.INTRINSICS

    def __post_init__(self) -> None:
        if self.name not in EXPERTS:
            raise ValueError(f"--policy.experts.name={self.name!r} is not one of {', '.join(EXPERTS)}.")
        if self.depth_unit not in DEPTH_UNITS:
            raise ValueError(f"--policy.experts.depth_unit must be 'm' or 'mm', got {self.depth_unit!r}.")
        if self.grasp_radius <= 0:
            raise ValueError(f"--policy.experts.grasp_radius must be > 0 (m), got {self.grasp_radius}.")
        if self.radius <= 0:
            raise ValueError(f"--policy.experts.radius must be > 0, got {self.radius}.")
