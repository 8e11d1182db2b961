"""The floating suction gripper's parameters (pure data), shared by the world, the labels and the loader."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SuctionConfig:
    """The floating suction gripper's approach and pull, shared by the world (physics) and the labels.

    Attributes:
        approach_backoff: the gripper starts this far behind the contact point, along ``-up``.
        approach_overshoot: it moves at most this far past the contact point looking for a first contact.
        seal_angle_deg: the cup seals only if its z-axis is within this angle of the touched face's inward
            normal; otherwise nothing is attached.
        pull_speed: the gripper's commanded speed backwards along its z-axis (units/s).
        pull_time: how long it pulls (s).
        force_limit: the most force the gripper's controller applies (a compliant, force-limited arm).
        timestep: the physics step (s).
        damping_per_lever: a revolute joint's damping is this times its part's ``min_lever``, so a pull closer
            than about ``min_lever / 1.7`` to the hinge turns the part by less than 0.1 rad.
        prismatic_damping: a prismatic joint's damping.
        success_threshold: the target joint must open by more than this (m or rad).
    """

    approach_backoff: float = 0.3
    approach_overshoot: float = 0.1
    seal_angle_deg: float = 30.0
    pull_speed: float = 1.0
    pull_time: float = 0.5
    force_limit: float = 30.0
    timestep: float = 1.0 / 250.0
    damping_per_lever: float = 600.0
    prismatic_damping: float = 5.0
    success_threshold: float = 0.1


DEFAULT_SUCTION = SuctionConfig()
"""The gripper every scene uses unless told otherwise."""


__all__ = ["DEFAULT_SUCTION", "SuctionConfig"]
