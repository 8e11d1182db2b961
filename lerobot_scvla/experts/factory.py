"""The slow system's experts by name (``--policy.experts.name``): :func:`make_expert`.

* ``depth``: :class:`~lerobot_scvla.experts.geometric.DepthSurfaceExpert` (``--policy.experts.radius``);
* ``repeat``: :class:`~lerobot_scvla.experts.geometric.RepeatExpert`;
* ``grasp``: :class:`~lerobot_scvla.experts.grasp.GraspExpert` (``--policy.experts.grasp_radius``);
* ``learned``: :class:`~lerobot_scvla.experts.learned.LearnedExpert`, the learned position expert, the
  reasoning expert and the point-cloud rotation expert, loaded from ``--policy.experts.path``.
"""

from __future__ import annotations

from lerobot_scvla.experts.base import Expert
from lerobot_scvla.experts.configuration_experts import EXPERTS, ExpertsConfig
from lerobot_scvla.experts.geometric import DepthSurfaceExpert, RepeatExpert


def make_expert(config: ExpertsConfig) -> Expert:
    """The expert ``config.name`` names.

    Args:
        config: the experts' settings (the policy's ``--policy.experts.*``).

    Raises:
        ValueError: naming the known experts.
    """
    if config.name == "depth":
        return DepthSurfaceExpert(radius=config.radius)
    if config.name == "repeat":
        return RepeatExpert()
    if config.name == "grasp":
        from lerobot_scvla.experts.grasp import GraspExpert

        return GraspExpert(radius=config.grasp_radius)
    if config.name == "learned":
        from lerobot_scvla.experts.learned import LearnedExpert

        return LearnedExpert.from_path(config.path)
    raise ValueError(f"Unknown expert {config.name!r}; known: {', '.join(EXPERTS)}.")


__all__ = ["EXPERTS", "ExpertsConfig", "make_expert"]
