"""What the viewer shows, as plain data: one camera, the attempts made in front of it, their facts and text.

A dataset sample and a rollout episode both become an :class:`EpisodeView`; the Rerun loggers
(:mod:`~lerobot_scvla.viz.log_sample`, :mod:`~lerobot_scvla.viz.log_rollout`) and the matplotlib summary
(:mod:`~lerobot_scvla.viz.summary_png`) draw from it, so the recording and the picture always agree.

Poses are the contract's camera-frame (OpenCV) 9-float poses; the camera's ``extrinsics`` (world→camera)
place them in the world frame, which is the frame of every 3-D entity.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.scenes import SceneKey

ViewKind = Literal["sample", "rollout"]


@dataclass
class CameraFrame:
    """The camera and what it saw before the first attempt.

    Attributes:
        intrinsics: ``(3, 3)`` pinhole matrix.
        extrinsics: ``(3, 4)`` world→camera ``[R | t]`` (OpenCV).
        width: image width in pixels.
        height: image height in pixels.
        front: ``(H, W, 3)`` uint8 RGB before the attempt, or ``None``.
        depth: ``(H, W)`` float depth along the camera z axis in metres (0 = nothing), or ``None``.
    """

    intrinsics: NDArray[np.float64]
    extrinsics: NDArray[np.float64]
    width: int
    height: int
    front: NDArray[np.uint8] | None = None
    depth: NDArray[np.float32] | None = None


@dataclass
class Candidates:
    """Expert candidate poses with their scores.

    Attributes:
        poses: ``(K, 9)`` camera-frame poses, best first.
        scores: ``(K,)`` scores.
        source: who proposed them (an expert's name, ``privileged_noise``, ``learned``).
        answered_by: the model that answered for the expert, if another (e.g. a reasoning VLM).
    """

    poses: NDArray[np.float64]
    scores: NDArray[np.float64]
    source: str = "expert"
    answered_by: str = ""

    @property
    def name(self) -> str:
        """``source`` or ``source (answered_by)``."""
        return (
            f"{self.source} ({self.answered_by})"
            if self.answered_by not in ("", self.source)
            else self.source
        )


@dataclass
class AttemptView:
    """One executed (or stopped) attempt.

    Attributes:
        index: 0-based attempt index in the episode.
        pose: the 9-float camera-frame pose (the stop pose when ``stopped``).
        system: ``fast`` | ``slow`` | ``stop`` | ``other`` | ``action`` (a dataset's verified pose).
        success: the pull succeeded; ``None`` if unknown.
        cause: ``none`` | ``position`` | ``rotation`` | ``both`` | ``other``.
        displacement: joint displacement in the opening direction, or ``None``.
        stopped: the policy sent the stop action (nothing was executed).
        label: a short name shown beside the arrows.
        end_state: ``(H, W, 3)`` uint8 RGB after the attempt, or ``None``.
        touch_world: ``(3,)`` where the re-executed approach first touched (world frame), or ``None``.
        prompts: prompt text per family (``fast``, ``detect``, ``cause``, ``correct``, ...).
        answers: the model's answer per family.
        candidates: expert candidates proposed for this attempt.
        heatmap: ``(H, W)`` position-expert heat map of this attempt's expert call, where known.
        seconds: the policy's decision time, or ``None``.
        notes: anything worth flagging (e.g. a re-execution that disagrees with the log).
    """

    index: int
    pose: NDArray[np.float64]
    system: str
    success: bool | None
    cause: str = "none"
    displacement: float | None = None
    stopped: bool = False
    label: str = ""
    end_state: NDArray[np.uint8] | None = None
    touch_world: NDArray[np.float64] | None = None
    prompts: dict[str, str] = field(default_factory=dict)
    answers: dict[str, str] = field(default_factory=dict)
    candidates: list[Candidates] = field(default_factory=list)
    heatmap: NDArray[np.float64] | None = None
    seconds: float | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def outcome(self) -> str:
        """``success`` | ``failure`` | ``stopped`` | ``unknown``."""
        if self.stopped:
            return "stopped"
        if self.success is None:
            return "unknown"
        return "success" if self.success else "failure"

    @property
    def name(self) -> str:
        """The label, or ``attempt <k>``."""
        return self.label or f"attempt {self.index}"


@dataclass
class EpisodeView:
    """A dataset sample or a rollout episode, ready to draw.

    Attributes:
        kind: ``sample`` or ``rollout``.
        title: a one-line title (dataset and episode, or scene key).
        task: the plain task (``open the drawer``).
        camera: the camera and its pre-attempt images.
        attempts: the attempts in order (a sample has one, plus its verified ``action``).
        reference: a dataset's verified action when it differs from the attempt, else ``None``.
        candidates: a sample's expert candidates (a rollout keeps them per attempt).
        affordance: ``(H, W)`` bool mask of the target's affordance region, where known.
        heatmap: ``(H, W)`` float position-expert heat map (any range; drawn normalized), where known.
        scene: the scene key, where known.
        facts: extra ``name: value`` lines (scene index, failure id, candidate source, ...).
        notes: episode-level remarks (why the affordance is missing, a reproduction mismatch, ...).
    """

    kind: ViewKind
    title: str
    task: str
    camera: CameraFrame
    attempts: list[AttemptView]
    reference: AttemptView | None = None
    candidates: list[Candidates] = field(default_factory=list)
    affordance: NDArray[np.bool_] | None = None
    heatmap: NDArray[np.float64] | None = None
    scene: SceneKey | None = None
    facts: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    @property
    def all_poses(self) -> list[AttemptView]:
        """The attempts, then the reference (if any)."""
        return [*self.attempts, *([self.reference] if self.reference is not None else [])]

    @property
    def succeeded(self) -> bool:
        """Whether any attempt succeeded."""
        return any(a.success for a in self.attempts)
