"""The slow system's experts by name (``--policy.expert``): :func:`make_expert`.

* ``depth``: :class:`~lerobot_scvla.experts.geometric.DepthSurfaceExpert` (``--policy.expert_radius``);
* ``repeat``: :class:`~lerobot_scvla.experts.geometric.RepeatExpert`;
* ``learned``: :class:`~lerobot_scvla.experts.learned.LearnedExpert`, the learned position expert, the
  reasoning expert and the point-cloud rotation expert, loaded from ``--policy.expert_path``.
"""

from __future__ import annotations

from typing import Protocol

from lerobot_scvla.experts.base import Expert
from lerobot_scvla.experts.geometric import DepthSurfaceExpert, RepeatExpert

EXPERTS = ("depth", "repeat", "learned")
"""The names :func:`make_expert` knows (``--policy.expert``)."""


class ExpertSettings(Protocol):
    """The settings :func:`make_expert` reads (the policy's config has them)."""

    @property
    def expert(self) -> str:
        """The expert's name, one of :data:`EXPERTS`."""
        ...

    @property
    def expert_radius(self) -> float:
        """The ``depth`` expert's ring spacing, as a fraction of the image width."""
        ...

    @property
    def expert_path(self) -> str:
        """The ``learned`` experts' folder."""
        ...


def make_expert(config: ExpertSettings) -> Expert:
    """The expert ``config.expert`` names.

    Args:
        config: the settings (e.g. :class:`~lerobot_scvla.policy.configuration_scvla.SCVLAConfig`).

    Raises:
        ValueError: naming the known experts.
    """
    if config.expert == "depth":
        return DepthSurfaceExpert(radius=config.expert_radius)
    if config.expert == "repeat":
        return RepeatExpert()
    if config.expert == "learned":
        from lerobot_scvla.experts.learned import LearnedExpert

        return LearnedExpert.from_path(config.expert_path)
    raise ValueError(f"Unknown expert {config.expert!r}; known: {', '.join(EXPERTS)}.")
