"""The learned experts behind the slow system's :class:`~lerobot_scvla.experts.base.Expert` interface.

``--policy.experts.name=learned --policy.experts.path=<dir>``: ``<dir>`` is a position-expert checkpoint
(``config.json`` + ``model.safetensors``, from ``scvla-train-position-expert``), optionally with an
``experts.json`` (:class:`LearnedExpertConfig`: how many candidates the reasoning expert sees, the rotation
expert's box, the reasoning endpoint). The experts are asked as the cause demands (paper, Section 3.2.2):

* **position**: the position expert's top ``top_k`` contact points -> the reasoning expert selects ``n``;
  each candidate keeps the failed rotation (the position expert only moves the point);
* **rotation**: the rotation expert in the box around the failed contact's pixel gives ``n`` rotations at
  that point;
* **both** (and ``other``): position first, then the rotation expert at each selected point, the first
  seeded with the best one.

:meth:`LearnedExpert.zero_shot` is the experts' own pose without a failed one (position -> reasoning ->
rotation), the paper's "Experts" row. Every query is recorded as an
:class:`~lerobot_scvla.rollout_log.ExpertCall` (``position``, ``reasoning``, ``rotation``) whose
``answered_by`` says who answered: ``position_net``, ``endpoint:<model>`` or ``offline_rule: <reason>``,
``pca_box``. Candidates in every call are 9-float camera-frame poses; the position call's rotation is the
camera ray (the position expert gives none).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import override

import draccus
import numpy as np
from numpy.typing import NDArray

from lerobot_scvla import pose as pose_lib
from lerobot_scvla.experts.base import Expert, ExpertFeedback, ExpertObservation
from lerobot_scvla.experts.position import ContactPoints, PositionExpert
from lerobot_scvla.experts.reasoning import ReasoningExpert, ReasoningExpertConfig, Selection
from lerobot_scvla.experts.rotation import RotationExpert, RotationExpertConfig, SurfaceFrame
from lerobot_scvla.experts.views import RGBDView
from lerobot_scvla.rollout_log import ExpertCall
from lerobot_scvla.schema import FailureCause

EXPERTS_CONFIG_NAME = "experts.json"


@dataclass
class LearnedExpertConfig:
    """How the learned experts are combined (``experts.json`` beside the position checkpoint).

    Attributes:
        top_k: contact points the position expert proposes to the reasoning expert.
        rotation: the rotation expert.
        reasoning: the reasoning expert (its endpoint; no ``base_url`` = the offline rule).
    """

    top_k: int = 8
    rotation: RotationExpertConfig = field(default_factory=RotationExpertConfig)
    reasoning: ReasoningExpertConfig = field(default_factory=ReasoningExpertConfig)

    def __post_init__(self) -> None:
        if self.top_k < 1:
            raise ValueError(f"top_k must be >= 1, got {self.top_k}.")

    def save(self, directory: str | Path) -> Path:
        """Writes ``experts.json`` into ``directory`` (never an API key: only the variable's name)."""
        path = Path(directory) / EXPERTS_CONFIG_NAME
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "w") as f, draccus.config_type("json"):
            draccus.dump(self, f, indent=4)
        return path

    @classmethod
    def load(cls, directory: str | Path) -> LearnedExpertConfig:
        """``directory/experts.json``, or the defaults when there is none."""
        path = Path(directory) / EXPERTS_CONFIG_NAME
        if not path.is_file():
            return cls()
        with draccus.config_type("json"):
            return draccus.parse(cls, str(path), args=[])


def _ray_pose(point: NDArray[np.float64]) -> NDArray[np.float64]:
    """A pose at ``point`` approaching along the camera ray (forward: the camera's x axis, orthogonalized)."""
    up = point / max(float(np.linalg.norm(point)), 1e-9)
    return pose_lib.orthonormalize(np.concatenate([point, up, [1.0, 0.0, 0.0]]))


def _call(
    expert: str, poses: list[NDArray[np.float64]], scores: list[float], by: str, start: float
) -> ExpertCall:
    arr = np.asarray(poses, dtype=np.float64).reshape(-1, pose_lib.POSE_DIM)
    return ExpertCall(
        expert=expert,
        candidates=arr.round(6).tolist(),
        scores=[round(float(s), 6) for s in scores],
        answered_by=by,
        seconds=time.perf_counter() - start,
    )


class LearnedExpert(Expert):
    """Position (learned) -> reasoning (VLM or offline rule) -> rotation (point cloud), as the cause asks.

    Args:
        position: the trained position expert.
        config: how the experts are combined.
    """

    name = "learned"

    def __init__(self, position: PositionExpert, config: LearnedExpertConfig | None = None):
        self.config = config or LearnedExpertConfig()
        self.position = position
        self.rotation = RotationExpert(self.config.rotation)
        self.reasoning = ReasoningExpert(self.config.reasoning, self.rotation)
        self.last_selection: Selection | None = None
        """The reasoning expert's last selection (its question and answer, for a rollout log)."""

    @classmethod
    def from_path(
        cls, path: str | Path, device: str = "cpu", config: LearnedExpertConfig | None = None
    ) -> LearnedExpert:
        """The experts of a position checkpoint folder (and its ``experts.json``, unless ``config`` is given).

        Raises:
            ValueError: for an empty path.
            FileNotFoundError: naming what is missing.
        """
        if not str(path).strip():
            raise ValueError(
                "The learned experts need a position expert: pass --policy.experts.path=<dir> "
                "(--policy.expert_path=<dir> for scvla_experts; a folder "
                "written by scvla-train-position-expert)."
            )
        path = Path(path).expanduser()
        return cls(PositionExpert.from_pretrained(path, device), config or LearnedExpertConfig.load(path))

    # ---------------------------------------------------------------------------------------- stages
    def contacts(self, view: RGBDView, n: int, calls: list[ExpertCall]) -> tuple[ContactPoints, Selection]:
        """The position expert's top-k points and the reasoning expert's ``n`` of them (both recorded)."""
        start = time.perf_counter()
        points = self.position.predict(view, max(self.config.top_k, n))
        calls.append(
            _call(
                "position",
                [_ray_pose(p) for p in points.points],
                points.scores.tolist(),
                "position_net",
                start,
            )
        )
        selection = self.reasoning.select(view, points, n)
        self.last_selection = selection
        chosen = points.take(selection.indices)
        start = time.perf_counter()
        calls.append(
            ExpertCall(
                expert="reasoning",
                candidates=np.asarray([_ray_pose(p) for p in chosen.points]).round(6).reshape(-1, 9).tolist(),
                scores=[round(float(s), 6) for s in chosen.scores],
                answered_by=selection.answered_by,
                seconds=selection.seconds,
            )
        )
        return chosen, selection

    def rotations(
        self, view: RGBDView, pixels: list[tuple[int, int]], per_pixel: int, calls: list[ExpertCall]
    ) -> list[list[SurfaceFrame]]:
        """The rotation expert's frames at each pixel (recorded as one call)."""
        start = time.perf_counter()
        frames = [self.rotation.propose(view, u, v, per_pixel) for u, v in pixels]
        flat = [f for fs in frames for f in fs]
        calls.append(_call("rotation", [f.pose for f in flat], [f.score for f in flat], "pca_box", start))
        return frames

    def _framed(
        self,
        view: RGBDView,
        chosen: ContactPoints,
        fallback: Callable[[NDArray[np.float64]], NDArray[np.float64]],
        calls: list[ExpertCall],
    ) -> ExpertFeedback:
        """A pose at each chosen point with the rotation expert's frame there.

        Where no surface patch fits, ``fallback(point)`` gives the pose. Each pose scores the point's score
        times the frame's (half the point's without a frame).
        """
        frames = self.rotations(view, [tuple(map(int, p)) for p in chosen.pixels], 1, calls)
        poses, scores = [], []
        for i, fs in enumerate(frames):
            if fs:
                poses.append(fs[0].pose)
                scores.append(float(chosen.scores[i]) * (0.5 + 0.5 * fs[0].score))
            else:
                poses.append(fallback(np.asarray(chosen.points[i], dtype=np.float64)))
                scores.append(float(chosen.scores[i]) * 0.5)
        arr = np.asarray(poses, dtype=np.float64).reshape(-1, pose_lib.POSE_DIM)
        return ExpertFeedback(arr, np.asarray(scores, dtype=np.float64), calls)

    # ------------------------------------------------------------------------------------- interface
    def zero_shot(self, view: RGBDView, n: int) -> ExpertFeedback:
        """``n`` poses from the view alone: position -> reasoning -> rotation (the paper's "Experts")."""
        calls: list[ExpertCall] = []
        chosen, _ = self.contacts(view, n, calls)
        return self._framed(view, chosen, _ray_pose, calls)

    @override
    def propose(
        self, cause: FailureCause, obs: ExpertObservation, failed_pose: NDArray[np.float64], n: int
    ) -> ExpertFeedback:
        view = RGBDView.from_slow_observation(obs)
        return self.propose_for_view(cause, view, failed_pose, n)

    def propose_for_view(
        self, cause: FailureCause, view: RGBDView, failed_pose: NDArray[np.float64], n: int
    ) -> ExpertFeedback:
        """:meth:`propose` on a view (see the module docstring).

        Raises:
            ValueError: for the cause ``none`` (nothing failed).
        """
        if cause == FailureCause.NONE:
            raise ValueError("No expert feedback for an attempt that succeeded (cause none).")
        n = max(int(n), 1)
        failed = pose_lib.orthonormalize(np.asarray(failed_pose, dtype=np.float64))
        calls: list[ExpertCall] = []
        if cause == FailureCause.ROTATION:
            u, v = view.pixel_of(failed[pose_lib.POINT])
            frames = self.rotations(view, [(u, v)], n, calls)[0]
            if not frames:
                return ExpertFeedback(failed[None].copy(), np.ones(1), calls)
            poses = [f.pose for f in frames]
            return ExpertFeedback(np.asarray(poses), np.asarray([f.score for f in frames]), calls)
        chosen, _ = self.contacts(view, n, calls)
        if cause == FailureCause.POSITION:
            poses = [
                np.concatenate([p, failed[pose_lib.UP], failed[pose_lib.FORWARD]]) for p in chosen.points
            ]
            return ExpertFeedback(np.asarray(poses).reshape(-1, 9), chosen.scores.copy(), calls)
        # Where there is no patch to fit, keep the failed rotation at the new point.
        return self._framed(
            view, chosen, lambda p: np.concatenate([p, failed[pose_lib.UP], failed[pose_lib.FORWARD]]), calls
        )
