"""The slow system's side of the experts: what an expert sees, what it answers, and its interface.

An :class:`Expert` sees only what a real robot has — the images, depth, the camera intrinsics and
extrinsics and the failed pose — never labels: an :class:`ExpertObservation` (the slow system's
:class:`~lerobot_scvla.policy.slow_system.SlowObservation` is one). It answers an :class:`ExpertFeedback`,
candidate poses best first. The experts behind the interface are the geometric stand-ins
(:mod:`lerobot_scvla.experts.geometric`) and the learned experts (:mod:`lerobot_scvla.experts.learned`);
:func:`lerobot_scvla.experts.factory.make_expert` builds the one a config names.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.rollout_log import ExpertCall

if TYPE_CHECKING:
    import torch

    from lerobot_scvla.schema import FailureCause


class ExpertObservation(Protocol):
    """What an expert reads of the slow system's observation of one env (no labels)."""

    @property
    def task(self) -> str:
        """The plain task."""
        ...

    @property
    def images(self) -> Mapping[str, torch.Tensor]:
        """``role -> (3, H, W)`` model images (``front``: before the attempt, ``end_state``: after it)."""
        ...

    @property
    def depth(self) -> NDArray[np.float64] | None:
        """``(H, W)`` depth in metres along the camera's z axis, or ``None``."""
        ...

    @property
    def intrinsics(self) -> NDArray[np.float64] | None:
        """``(3, 3)`` camera matrix of the depth image, or ``None``."""
        ...

    @property
    def extrinsics(self) -> NDArray[np.float64] | None:
        """``(3, 4)`` world -> camera, or ``None``."""
        ...


@dataclass
class ExpertFeedback:
    """Candidate poses from the experts, best first.

    Attributes:
        poses: ``(n, 9)`` poses in the camera's OpenCV frame, scene units (not normalized).
        scores: ``(n,)`` confidence, higher is better.
        calls: the expert queries made (for the rollout log).
    """

    poses: NDArray[np.float64]
    scores: NDArray[np.float64]
    calls: list[ExpertCall] = field(default_factory=list)

    def __len__(self) -> int:
        return int(self.poses.shape[0])


class Expert(ABC):
    """Proposes candidate poses after a failure of a known cause."""

    name: str = "expert"

    @abstractmethod
    def propose(
        self, cause: FailureCause, obs: ExpertObservation, failed_pose: NDArray[np.float64], n: int
    ) -> ExpertFeedback:
        """Up to ``n`` candidates, best first.

        Args:
            cause: the failure cause the slow system diagnosed.
            obs: what the robot sees now (images, depth, camera).
            failed_pose: the failed pose (camera frame, scene units).
            n: how many candidates (one per remaining correction).
        """
