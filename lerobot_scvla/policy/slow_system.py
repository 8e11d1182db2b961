"""The slow system: after a failure, detection -> cause -> experts -> correction (paper, Section 3.2.2).

The policy asks the fast system on an episode's first attempt and :meth:`SlowSystem.step` on every later one.
:class:`SlowSystem` is the interface (one decision per attempt); :class:`SelfCorrection` is the paper's
episode logic over four questions:

1. ``detect(obs, executed pose)`` on the initial view, the end state and the executed pose — "done"
   (``P(yes) >= --policy.slow.detect_threshold``) sends the stop action (so a wrong "yes" costs the episode,
   as on a real robot);
2. once per episode, after the first failure: ``cause(...)`` (position / rotation / both) and
   ``experts(cause, obs, failed pose)`` — the candidates, one per allowed correction; only the experts the
   cause calls for, unless ``--policy.ablations.expert_selection=both``;
3. ``correct(obs, first failed pose, cause, candidate k)`` for correction ``k``; after ``max_corrections``
   corrections (or when candidates run out) the policy stops.

:class:`ModelSlowSystem` asks the policy's own model with its prompts (:mod:`lerobot_scvla.policy.text`) and
takes candidates from an :class:`~lerobot_scvla.experts.base.Expert`. :class:`OracleGatedSlowSystem` replaces
detection and cause with the env's oracle labels when the observation carries them (``--env.oracle_labels``),
for labelled ablations. Two baselines with the same attempt budget: :class:`FastResampleSlowSystem`
("Fast x(n+1)": the fast prompt sampled again on each later attempt) and :class:`FastThenExpertsSlowSystem`
(the fast pose, then the experts' candidates, no detection). :func:`make_slow_system` builds the one
``--policy.ablations.slow_system`` names; other experts plug in through ``--policy.experts.name`` or
:meth:`lerobot_scvla.policy.modeling_scvla.SCVLAPolicy.set_slow_system`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol, override

import numpy as np
import torch
from numpy.typing import NDArray

from lerobot_scvla import keys
from lerobot_scvla import pose as pose_lib
from lerobot_scvla.experts.base import Expert, ExpertFeedback
from lerobot_scvla.policy import contact_surface
from lerobot_scvla.policy.configuration_blocks import FAST_RESAMPLE, FAST_THEN_EXPERTS, SLOW_SYSTEMS
from lerobot_scvla.policy.decoding import DecodeResult
from lerobot_scvla.policy.text import pose_text, prompts
from lerobot_scvla.rollout_log import CORRECTION, DETECTED_SUCCESS, ExpertCall
from lerobot_scvla.schema import ANSWERED_CAUSES, FailureCause

if TYPE_CHECKING:
    from lerobot_scvla.policy.configuration_scvla import SCVLAConfig

DETECT_SCORE = "detect.p_yes"
"""The trace's score key of the detector's probability of "done"."""


@dataclass(frozen=True)
class SlowSettings:
    """What a slow system reads of the policy's config (:meth:`from_config`).

    Attributes:
        max_corrections: later attempts the slow system may spend (``--policy.slow.max_corrections``).
        detect_threshold: ``P(yes)`` at which detection says "done" (``--policy.slow.detect_threshold``).
        expert_selection: ``adaptive`` or ``both`` (``--policy.ablations.expert_selection``).
        correct_with: ``model`` or ``candidate`` (``--policy.ablations.correct_with``).
        constrained_decoding: whether answers carry their probability
            (``--policy.ablations.constrained_decoding``).
        resample_temperature: the fast prompt's sampling temperature of ``fast_resample``.
        keyframes: the keyframe prompts (a 7-DoF action): detection asks whether the task can still
            finish, the cause may be the gripper (:mod:`lerobot_scvla.policy.keyframe_slow_system`).
        quote_gripper: the keyframe prompts quote the executed keyframe's gripper command (a checkpoint
            trained on ``observation.attempt.gripper``; older keyframe checkpoints were not).
        cause_surface: the cause prompt quotes the surface at the executed contact
            (``--policy.ablations.cause_surface``).
    """

    max_corrections: int = 3
    detect_threshold: float = 0.5
    expert_selection: str = "adaptive"
    correct_with: str = "model"
    constrained_decoding: bool = True
    resample_temperature: float = 1.0
    keyframes: bool = False
    quote_gripper: bool = False
    cause_surface: bool = False

    @classmethod
    def from_config(cls, config: SCVLAConfig) -> SlowSettings:
        """The settings of ``config``'s ``slow`` and ``ablations`` blocks."""
        return cls(
            max_corrections=config.slow.max_corrections,
            detect_threshold=config.slow.detect_threshold,
            expert_selection=config.ablations.expert_selection,
            correct_with=config.ablations.correct_with,
            constrained_decoding=config.ablations.constrained_decoding,
            resample_temperature=config.ablations.resample_temperature,
            keyframes=config.with_gripper,
            quote_gripper=config.with_gripper and keys.ATTEMPT_GRIPPER in config.input_features,
            cause_surface=config.ablations.cause_surface and not config.with_gripper,
        )

    def gripper(self, obs: SlowObservation) -> bool | None:
        """The executed gripper command to quote in ``obs``'s prompts (``None``: not quoted)."""
        return obs.executed_gripper_open if self.quote_gripper else None


def pose_from_answer(result: DecodeResult, dim: int = 9) -> NDArray[np.float64]:
    """The normalized pose of a pose answer (``dim`` 10: and the gripper, +1 open / -1 closed).

    An unparsable free answer gives the middle of the range.
    """
    if not result.parsed:
        return np.zeros(dim)
    return pose_text.answer_values(result.values)  # type: ignore[arg-type]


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
        executed_gripper_open: the executed keyframe's gripper command (keyframe tasks), or ``None``.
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
    executed_gripper_open: bool | None = None

    def family_images(self, family: str, keyframes: bool = False) -> list[tuple[str, torch.Tensor]]:
        """The images ``family`` sees (:func:`lerobot_scvla.policy.text.prompts.family_image_roles`).

        Raises:
            KeyError: naming a missing image.
        """
        out = []
        for role in prompts.family_image_roles(family, keyframes):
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

    def ask(
        self, family: str, text: str, images: list[tuple[str, torch.Tensor]], temperature: float = 0.0
    ) -> DecodeResult:
        """Answers prompt ``text`` of ``family`` about ``images`` (sampled when ``temperature > 0``)."""
        ...


@dataclass
class SlowDecision:
    """The slow system's decision for one attempt: a normalized pose, or ``None`` for the stop action."""

    pose: NDArray[np.float64] | None
    reason: str


class SlowSystem(ABC):
    """One decision per attempt after the first. Implementations record their prompts in :attr:`trace`.

    Args:
        settings: the budget and thresholds (default: the config's defaults).

    Attributes:
        name: the rollout log's ``system`` of the poses it sends.
    """

    name = "slow"

    def __init__(self, settings: SlowSettings | None = None) -> None:
        self.settings = settings or SlowSettings()
        self.trace = SlowTrace()

    def begin(self) -> SlowTrace:
        """Starts a new decision's trace and returns it."""
        self.trace = SlowTrace()
        return self.trace

    @abstractmethod
    def step(self, obs: SlowObservation, state: EpisodeState) -> SlowDecision:
        """The pose of attempt ``obs.attempt`` (>= 1), or the stop action; updates the episode's ``state``."""


class SelfCorrection(SlowSystem):
    """The paper's self-correction over four questions (see the module docstring)."""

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

    @override
    def step(self, obs: SlowObservation, state: EpisodeState) -> SlowDecision:
        """Detection and, if needed, cause, experts (once per episode) and one correction."""
        if obs.executed_pose is None:
            raise ValueError("A later attempt needs the executed pose (observation.attempt.pose).")
        budget = self.settings.max_corrections
        if self.detect(obs, obs.executed_pose):
            state.stopped = True
            return SlowDecision(None, DETECTED_SUCCESS)
        if state.corrections >= budget:
            state.stopped = True
            return SlowDecision(None, "out of corrections")
        if state.cause is None:
            state.failed_pose = np.asarray(obs.executed_pose, np.float64).copy()
            state.cause = self.cause(obs, state.failed_pose)
            state.feedback = self.experts(state.cause, obs, state.failed_pose, budget)
        if state.feedback is None or state.corrections >= len(state.feedback):
            state.stopped = True
            return SlowDecision(None, "out of candidates")
        candidate = state.feedback.poses[state.corrections]
        pose = self.correct(obs, state.failed_pose, state.cause, candidate)  # type: ignore[arg-type]
        state.corrections += 1
        return SlowDecision(np.asarray(pose, np.float64), f"{CORRECTION} {state.corrections}")


class ModelSlowSystem(SelfCorrection):
    """Detection, cause and correction asked of the policy's model; candidates from ``expert``.

    Args:
        model: the policy (its :meth:`ask`).
        expert: the candidate generator.
        settings: the budget and thresholds.
    """

    def __init__(self, model: PromptModel, expert: Expert, settings: SlowSettings | None = None):
        super().__init__(settings)
        self.model = model
        self.expert = expert

    def _ask(self, family: str, text: str, obs: SlowObservation) -> DecodeResult:
        result = self.model.ask(family, text, obs.family_images(family, self.settings.keyframes))
        self.trace.prompts[family] = text
        self.trace.answers[family] = result.text
        return result

    def p_done(self, obs: SlowObservation, executed_pose: NDArray[np.float64]) -> float:
        """The model's probability that the task is done (``yes``, renormalized over yes / no).

        Recorded in the trace's scores as ``detect.p_yes``; an unparsable free answer counts as 0.
        """
        bins = obs.normalizer.bins(executed_pose)
        text = prompts.render_detect_prompt(
            obs.task, bins, self.settings.keyframes, self.settings.gripper(obs)
        )
        result = self._ask(prompts.DETECT, text, obs)
        if not result.parsed:
            p_yes = 0.0
        else:
            p_chosen = math.exp(result.logprob) if self.settings.constrained_decoding else 1.0
            p_yes = p_chosen if result.values[0] == prompts.YES else 1.0 - p_chosen  # type: ignore[index]
        self.trace.scores[DETECT_SCORE] = round(p_yes, 6)
        return p_yes

    @override
    def detect(self, obs: SlowObservation, executed_pose: NDArray[np.float64]) -> bool:
        return self.p_done(obs, executed_pose) >= self.settings.detect_threshold

    @override
    def cause(self, obs: SlowObservation, executed_pose: NDArray[np.float64]) -> FailureCause:
        bins = obs.normalizer.bins(executed_pose)
        text = prompts.render_cause_prompt(
            obs.task,
            bins,
            self.settings.keyframes,
            self.settings.gripper(obs),
            surface_bins=self._surface_bins(obs, executed_pose) if self.settings.cause_surface else False,
        )
        result = self._ask(prompts.CAUSE, text, obs)
        if not result.parsed:  # every expert (articulated tasks), or the most common keyframe fault
            return FailureCause.POSITION if self.settings.keyframes else FailureCause.BOTH
        return FailureCause.from_word(result.values[0])  # type: ignore[index]

    @staticmethod
    def _surface_bins(obs: SlowObservation, executed_pose: NDArray[np.float64]) -> list[int] | None:
        if obs.depth is None or obs.intrinsics is None:
            raise ValueError(
                "This checkpoint's cause prompt quotes the surface at the contact "
                "(--policy.ablations.cause_surface=true), which needs observation.images.depth and "
                "observation.camera.intrinsics; the observation lacks them (the library's envs and builders "
                "provide both)."
            )
        up = contact_surface.contact_surface_up(obs.depth, obs.intrinsics, executed_pose, obs.extrinsics)
        return contact_surface.surface_up_bins(up, obs.normalizer.scale, obs.normalizer.offset)

    @override
    def experts(
        self, cause: FailureCause, obs: SlowObservation, failed_pose: NDArray[np.float64], n: int
    ) -> ExpertFeedback:
        asked = FailureCause.BOTH if self.settings.expert_selection == "both" else cause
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
        if self.settings.correct_with == "candidate":
            # The ablation "experts correct alone": the candidate itself, the model not asked.
            self.trace.answers[prompts.CORRECT] = "candidate"
            return obs.normalizer.normalize(candidate)
        text = prompts.render_correct_prompt(
            obs.task, obs.normalizer.bins(failed_pose), cause, obs.normalizer.bins(candidate)
        )
        result = self._ask(prompts.CORRECT, text, obs)
        if not result.parsed:
            return obs.normalizer.normalize(candidate)
        # The pose only: a 7-DoF answer's gripper word is the policy's to keep (it takes the fast answer's).
        return pose_text.answer_values(result.values)[: pose_lib.POSE_DIM]  # type: ignore[arg-type]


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


class FastResampleSlowSystem(SlowSystem):
    """The "Fast x(n+1)" baseline: no self-correction; each later attempt samples the fast prompt again.

    Attempts ``1 .. max_corrections`` sample the fast answer at ``resample_temperature`` (the policy's
    sampler is seeded with ``--policy.cofinetune.prompt_seed``); the attempt after them stops.

    Args:
        model: the policy (its :meth:`ask`).
        settings: the budget and the temperature.
    """

    name = "fast_resample"

    def __init__(self, model: PromptModel, settings: SlowSettings | None = None):
        super().__init__(settings)
        self.model = model

    @override
    def step(self, obs: SlowObservation, state: EpisodeState) -> SlowDecision:
        if obs.attempt > self.settings.max_corrections:
            state.stopped = True
            return SlowDecision(None, "out of resamples")
        text = prompts.render_fast_prompt(obs.task)
        result = self.model.ask(
            prompts.FAST, text, obs.family_images(prompts.FAST), self.settings.resample_temperature
        )
        self.trace.prompts[prompts.FAST] = text
        self.trace.answers[prompts.FAST] = result.text
        return SlowDecision(pose_from_answer(result), f"resample {obs.attempt}")


class FastThenExpertsSlowSystem(SlowSystem):
    """The "Fast-then-Experts" baseline: the fast pose, then the experts' candidates as they are.

    No detection and no cause: after the fast attempt the experts are asked once, as for the cause "both"
    (position and rotation), for ``max_corrections`` candidates, and attempt ``k`` sends candidate ``k``.
    The env ends the episode at the first success, so nothing has to judge it. What the model adds to the
    experts is the first pose, nothing else: the row to beat for the slow system's detection, cause and
    correction.

    Args:
        expert: the candidate generator.
        settings: the budget.
    """

    name = "fast_then_experts"

    def __init__(self, expert: Expert, settings: SlowSettings | None = None):
        super().__init__(settings)
        self.expert = expert

    @override
    def step(self, obs: SlowObservation, state: EpisodeState) -> SlowDecision:
        if obs.executed_pose is None:
            raise ValueError("A later attempt needs the executed pose (observation.attempt.pose).")
        if state.corrections >= self.settings.max_corrections:
            state.stopped = True
            return SlowDecision(None, "out of corrections")
        if state.feedback is None:
            state.failed_pose = np.asarray(obs.executed_pose, np.float64).copy()
            state.cause = FailureCause.BOTH
            state.feedback = self.expert.propose(
                FailureCause.BOTH, obs, state.failed_pose, self.settings.max_corrections
            )
            self.trace.expert_calls.extend(state.feedback.calls)
        if state.corrections >= len(state.feedback):
            state.stopped = True
            return SlowDecision(None, "out of candidates")
        candidate = state.feedback.poses[state.corrections]
        state.corrections += 1
        self.trace.answers[prompts.CORRECT] = "candidate"
        return SlowDecision(obs.normalizer.normalize(candidate), f"candidate {state.corrections}")


def make_slow_system(config: SCVLAConfig, model: PromptModel, expert: Expert) -> SlowSystem:
    """The slow system ``config.ablations.slow_system`` names, with the config's settings.

    Raises:
        ValueError: naming the known slow systems.
    """
    name = config.ablations.slow_system
    settings = SlowSettings.from_config(config)
    if name == "model" and settings.keyframes:
        from lerobot_scvla.policy.keyframe_slow_system import KeyframeSlowSystem

        return KeyframeSlowSystem(model, expert, settings)
    if name == "model":
        return ModelSlowSystem(model, expert, settings)
    if name == "oracle_gated":
        return OracleGatedSlowSystem(model, expert, settings)
    if name == FAST_RESAMPLE:
        return FastResampleSlowSystem(model, settings)
    if name == FAST_THEN_EXPERTS and settings.keyframes:
        from lerobot_scvla.policy.keyframe_experts import KeyframeFastThenExperts

        return KeyframeFastThenExperts(expert, settings)
    if name == FAST_THEN_EXPERTS:
        return FastThenExpertsSlowSystem(expert, settings)
    raise ValueError(f"Unknown slow system {name!r}; known: {', '.join(SLOW_SYSTEMS)}.")
