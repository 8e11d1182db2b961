"""The slow system: after a failure, detection -> cause -> experts -> correction (paper, Section 3.2.2).

:class:`SlowSystem` is the interface (four questions); :func:`slow_step` is the episode logic the policy runs
on every attempt after the first:

1. ``detect(obs, executed pose)`` on the initial view, the end state and the executed pose — "done"
   (``P(yes) >= --policy.detect_threshold``) sends the stop action (so a wrong "yes" costs the episode, as on
   a real robot);
2. once per episode, after the first failure: ``cause(...)`` (position / rotation / both) and
   ``experts(cause, obs, failed pose)`` — the candidates, one per allowed correction; only the experts the
   cause calls for, unless ``--policy.expert_selection=both``;
3. ``correct(obs, first failed pose, cause, candidate k)`` for correction ``k``; after ``max_corrections``
   corrections (or when candidates run out) the policy stops.

:class:`ModelSlowSystem` asks the policy's own model with its prompts (:mod:`lerobot_scvla.prompts`) and takes
candidates from an :class:`~lerobot_scvla.experts.base.Expert`. :class:`OracleGatedSlowSystem` replaces
detection and cause with the env's oracle labels when the observation carries them
(``--env.oracle_labels``), for labelled ablations. The real experts plug in through ``--policy.expert`` or
:meth:`lerobot_scvla.policy.modeling_scvla.SCVLAPolicy.set_slow_system`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol, override

import numpy as np
import torch
from numpy.typing import NDArray

from lerobot_scvla import pose_text, prompts
from lerobot_scvla.experts.base import Expert, ExpertFeedback
from lerobot_scvla.policy.decoding import DecodeResult
from lerobot_scvla.rollout_log import DETECTED_SUCCESS, ExpertCall
from lerobot_scvla.schema import ANSWERED_CAUSES, FailureCause

DETECT_SCORE = "detect.p_yes"
"""The trace's score key of the detector's probability of "done"."""


@dataclass(frozen=True)
class PoseNormalizer:
    """The normalizer's affine map for poses, ``normalized = scale * raw + offset`` (from the processor)."""

    scale: NDArray[np.float64]
    offset: NDArray[np.float64]

    def normalize(self, raw: NDArray[np.floating]) -> NDArray[np.float64]:
        """Scene units -> the model's [-1, 1] space."""
        return np.asarray(raw, np.float64) * self.scale + self.offset

    def unnormalize(self, normalized: NDArray[np.floating]) -> NDArray[np.float64]:
        """The model's space -> scene units."""
        scale = np.where(np.abs(self.scale) > 1e-12, self.scale, 1e-12)
        return (np.asarray(normalized, np.float64) - self.offset) / scale

    def bins(self, raw: NDArray[np.floating]) -> NDArray[np.int64]:
        """Prompt bins of a pose in scene units."""
        return pose_text.quantize(self.normalize(raw))


@dataclass
class SlowObservation:
    """One env's observation as the slow system and its experts see it (no labels, except oracle fields).

    Attributes:
        task: the plain task.
        images: ``role -> (3, H, W)`` model images (``front``, ``end_state``).
        executed_pose: the last attempt's pose (camera frame, scene units), or ``None``.
        normalizer: the action normalization for poses.
        depth: ``(H, W)`` depth in metres, or ``None``.
        intrinsics: ``(3, 3)`` camera matrix of the depth image, or ``None``.
        extrinsics: ``(3, 4)`` world -> camera, or ``None``.
        attempt: the attempt index about to be made.
        scene_index: the env's scene index (``-1`` if unknown).
        oracle_success: the env's label, only under ``--env.oracle_labels``.
        oracle_cause: the env's label, only under ``--env.oracle_labels``.
    """

    task: str
    images: dict[str, torch.Tensor]
    executed_pose: NDArray[np.float64] | None
    normalizer: PoseNormalizer
    depth: NDArray[np.float64] | None = None
    intrinsics: NDArray[np.float64] | None = None
    extrinsics: NDArray[np.float64] | None = None
    attempt: int = 0
    scene_index: int = -1
    oracle_success: bool | None = None
    oracle_cause: FailureCause | None = None

    def family_images(self, family: str) -> list[tuple[str, torch.Tensor]]:
        """The images ``family`` sees (:data:`lerobot_scvla.prompts.FAMILY_IMAGES`).

        Raises:
            KeyError: naming a missing image.
        """
        out = []
        for role in prompts.FAMILY_IMAGES[family]:
            if role not in self.images:
                raise KeyError(f"The {family} prompt needs the {role} image; the observation lacks it.")
            out.append((role, self.images[role]))
        return out


@dataclass
class SlowTrace:
    """What the slow system asked and answered during one decision (the policy's rollout-log half)."""

    prompts: dict[str, str] = field(default_factory=dict)
    answers: dict[str, str] = field(default_factory=dict)
    expert_calls: list[ExpertCall] = field(default_factory=list)
    scores: dict[str, float] = field(default_factory=dict)
    decision: str = ""


@dataclass
class EpisodeState:
    """Per-episode memory of the slow system (reset by ``policy.reset()`` and at attempt 0).

    Attributes:
        failed_pose: the first failed pose (the one every correction prompt quotes).
        cause: the diagnosed cause (asked once, after the first failure).
        feedback: the experts' candidates (asked once).
        corrections: corrections sent so far.
        stopped: the policy sent the stop action.
    """

    failed_pose: NDArray[np.float64] | None = None
    cause: FailureCause | None = None
    feedback: ExpertFeedback | None = None
    corrections: int = 0
    stopped: bool = False


class PromptModel(Protocol):
    """The policy's model as the slow system asks it."""

    def ask(self, family: str, text: str, images: list[tuple[str, torch.Tensor]]) -> DecodeResult:
        """Answers prompt ``text`` of ``family`` about ``images``."""
        ...


class SlowSystem(ABC):
    """The four questions of self-correction. Implementations record their prompts in :attr:`trace`."""

    def __init__(self) -> None:
        self.trace = SlowTrace()

    def begin(self) -> SlowTrace:
        """Starts a new decision's trace and returns it."""
        self.trace = SlowTrace()
        return self.trace

    @abstractmethod
    def detect(self, obs: SlowObservation, executed_pose: NDArray[np.float64]) -> bool:
        """Whether the task is done after ``executed_pose``."""

    @abstractmethod
    def cause(self, obs: SlowObservation, executed_pose: NDArray[np.float64]) -> FailureCause:
        """Why ``executed_pose`` failed: position, rotation or both."""

    @abstractmethod
    def experts(
        self, cause: FailureCause, obs: SlowObservation, failed_pose: NDArray[np.float64], n: int
    ) -> ExpertFeedback:
        """Up to ``n`` candidate poses for ``cause``, best first."""

    @abstractmethod
    def correct(
        self,
        obs: SlowObservation,
        failed_pose: NDArray[np.float64],
        cause: FailureCause,
        candidate: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """The corrected pose, normalized (the policy's output space)."""


class ModelSlowSystem(SlowSystem):
    """Detection, cause and correction asked of the policy's model; candidates from ``expert``.

    Args:
        model: the policy (its :meth:`ask`).
        expert: the candidate generator.
    """

    def __init__(self, model: PromptModel, expert: Expert):
        super().__init__()
        self.model = model
        self.expert = expert

    def _setting(self, name: str, default: Any) -> Any:
        return getattr(getattr(self.model, "config", None), name, default)

    def _ask(self, family: str, text: str, obs: SlowObservation) -> DecodeResult:
        result = self.model.ask(family, text, obs.family_images(family))
        self.trace.prompts[family] = text
        self.trace.answers[family] = result.text
        return result

    def p_done(self, obs: SlowObservation, executed_pose: NDArray[np.float64]) -> float:
        """The model's probability that the task is done (``yes``, renormalized over yes / no).

        Recorded in the trace's scores as ``detect.p_yes``; an unparsable free answer counts as 0.
        """
        text = prompts.render_detect_prompt(obs.task, obs.normalizer.bins(executed_pose))
        result = self._ask(prompts.DETECT, text, obs)
        if not result.parsed:
            p_yes = 0.0
        else:
            p_chosen = math.exp(result.logprob) if self._setting("constrained_decoding", True) else 1.0
            p_yes = p_chosen if result.values[0] == prompts.YES else 1.0 - p_chosen  # type: ignore[index]
        self.trace.scores[DETECT_SCORE] = round(p_yes, 6)
        return p_yes

    @override
    def detect(self, obs: SlowObservation, executed_pose: NDArray[np.float64]) -> bool:
        return self.p_done(obs, executed_pose) >= self._setting("detect_threshold", 0.5)

    @override
    def cause(self, obs: SlowObservation, executed_pose: NDArray[np.float64]) -> FailureCause:
        text = prompts.render_cause_prompt(obs.task, obs.normalizer.bins(executed_pose))
        result = self._ask(prompts.CAUSE, text, obs)
        if not result.parsed:
            return FailureCause.BOTH
        return FailureCause.from_word(result.values[0])  # type: ignore[index]

    @override
    def experts(
        self, cause: FailureCause, obs: SlowObservation, failed_pose: NDArray[np.float64], n: int
    ) -> ExpertFeedback:
        asked = FailureCause.BOTH if self._setting("expert_selection", "adaptive") == "both" else cause
        feedback = self.expert.propose(asked, obs, failed_pose, n)
        self.trace.expert_calls.extend(feedback.calls)
        return feedback

    @override
    def correct(
        self,
        obs: SlowObservation,
        failed_pose: NDArray[np.float64],
        cause: FailureCause,
        candidate: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        if self._setting("correct_with", "model") == "candidate":
            # The ablation "experts correct alone": the candidate itself, the model not asked.
            self.trace.answers[prompts.CORRECT] = "candidate"
            return obs.normalizer.normalize(candidate)
        text = prompts.render_correct_prompt(
            obs.task, obs.normalizer.bins(failed_pose), cause, obs.normalizer.bins(candidate)
        )
        result = self._ask(prompts.CORRECT, text, obs)
        if not result.parsed:
            return obs.normalizer.normalize(candidate)
        return pose_text.dequantize([int(v) for v in result.values])  # type: ignore[union-attr]


class OracleGatedSlowSystem(ModelSlowSystem):
    """:class:`ModelSlowSystem` with the env's oracle labels for detection and cause, when present."""

    @override
    def detect(self, obs: SlowObservation, executed_pose: NDArray[np.float64]) -> bool:
        if obs.oracle_success is None:
            return super().detect(obs, executed_pose)
        self.trace.answers[prompts.DETECT] = f"oracle:{prompts.YES if obs.oracle_success else prompts.NO}"
        return obs.oracle_success

    @override
    def cause(self, obs: SlowObservation, executed_pose: NDArray[np.float64]) -> FailureCause:
        if obs.oracle_cause not in ANSWERED_CAUSES:
            return super().cause(obs, executed_pose)
        self.trace.answers[prompts.CAUSE] = f"oracle:{obs.oracle_cause.word}"  # type: ignore[union-attr]
        return obs.oracle_cause  # type: ignore[return-value]


@dataclass
class SlowDecision:
    """The slow system's decision for one attempt: a normalized pose, or ``None`` for the stop action."""

    pose: NDArray[np.float64] | None
    reason: str


def slow_step(
    system: SlowSystem, obs: SlowObservation, state: EpisodeState, max_corrections: int
) -> SlowDecision:
    """Runs detection and, if needed, cause, experts and one correction (see the module docstring)."""
    if obs.executed_pose is None:
        raise ValueError("A later attempt needs the executed pose (observation.attempt.pose).")
    if system.detect(obs, obs.executed_pose):
        state.stopped = True
        return SlowDecision(None, DETECTED_SUCCESS)
    if state.corrections >= max_corrections:
        state.stopped = True
        return SlowDecision(None, "out of corrections")
    if state.cause is None:
        state.failed_pose = np.asarray(obs.executed_pose, np.float64).copy()
        state.cause = system.cause(obs, state.failed_pose)
        state.feedback = system.experts(state.cause, obs, state.failed_pose, max_corrections)
    if state.feedback is None or state.corrections >= len(state.feedback):
        state.stopped = True
        return SlowDecision(None, "out of candidates")
    candidate = state.feedback.poses[state.corrections]
    pose = system.correct(obs, state.failed_pose, state.cause, candidate)  # type: ignore[arg-type]
    state.corrections += 1
    return SlowDecision(np.asarray(pose, np.float64), f"correction {state.corrections}")


def make_slow_system(name: str, model: PromptModel, expert: Expert) -> SlowSystem:
    """The slow system ``name`` names (``model`` or ``oracle_gated``).

    ``fast_resample`` (the "Fast x(n+1)" baseline, handled by the policy itself) keeps a ``model`` slow
    system that it never calls.
    """
    systems: Mapping[str, type[ModelSlowSystem]] = {
        "model": ModelSlowSystem,
        "oracle_gated": OracleGatedSlowSystem,
        "fast_resample": ModelSlowSystem,
    }
    if name not in systems:
        raise ValueError(f"Unknown slow system {name!r}; known: {', '.join(systems)}.")
    return systems[name](model, expert)
