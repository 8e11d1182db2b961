"""The grasp expert in keyframe episodes: the Fast-then-Experts row (every fast grasp and its pull by the
expert) and the self-correcting slow system's corrections of a rejected grasp."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lerobot_scvla import pose as pose_lib
from lerobot_scvla.experts.base import ExpertFeedback
from lerobot_scvla.experts.grasp import GraspExpert
from lerobot_scvla.policy.decoding import DecodeResult
from lerobot_scvla.policy.keyframe_experts import (
    NO_GRASP,
    KeyframeFastThenExperts,
)
from lerobot_scvla.policy.keyframe_grasping import (
    EXPERT_GRASP,
    EXPERT_PRE_GRASP,
    EXPERT_PULL,
    GRASP_MOVE,
    MOVED_WITH_PART,
    PRE_GRASP_DISTANCE,
)
from lerobot_scvla.policy.keyframe_slow_system import NO_GRASP_FOUND, KeyframeMemory, KeyframeSlowSystem
from lerobot_scvla.policy.slow_system import PoseNormalizer, SlowObservation, SlowSettings
from lerobot_scvla.policy.text import pose_text, prompts
from lerobot_scvla.rollout_log import ExpertCall

UP, FORWARD = [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]
OPEN, CLOSED = 1.0, -1.0
SCALE, OFFSET = np.full(9, 0.5), np.full(9, 0.1)  # not the identity; the poses' bins unclipped


class _Expert(GraspExpert):
    """A grasp expert with scripted answers: its grasp is 5 cm along +y of the meant one; pulls along -z."""

    def __init__(self, grasp: bool = True, pull: bool = True):
        super().__init__()
        self.found, self.aims, self.asked = grasp, pull, []

    def propose(self, cause, obs, failed_pose, n):
        self.asked.append(np.asarray(failed_pose).copy())
        if not self.found:
            return ExpertFeedback(np.zeros((0, 9)), np.zeros(0))
        placed = np.asarray(failed_pose, np.float64).copy()
        placed[1] += 0.05
        call = ExpertCall(expert="grasp", candidates=[placed.tolist()], scores=[-0.05], answered_by="grasp",
                          seconds=0.0)  # fmt: skip
        return ExpertFeedback(placed[None], np.array([-0.05]), [call])

    def pull(self, obs, grasp):
        if not self.aims:
            return None
        out = np.asarray(grasp, np.float64).copy()
        out[2] -= self.stroke
        return out


def _obs() -> SlowObservation:
    images = {"front": torch.zeros(3, 8, 8)}
    return SlowObservation(
        "take the usb stick out of the computer", images, None, PoseNormalizer(SCALE, OFFSET)
    )


def _keyframe(point, gripper: float) -> np.ndarray:
    """A normalized keyframe of a point (scene units), the fixed orientation and a gripper command."""
    return np.append(np.concatenate([point, UP, FORWARD]) * SCALE + OFFSET, gripper)


def _scene(action: np.ndarray) -> np.ndarray:
    return (action[:9] - OFFSET) / SCALE


def _run(expert, answers, max_corrections=3):
    """Sends the fast ``answers`` through the row as the policy does: what it sent, its decisions, scores."""
    system = KeyframeFastThenExperts(expert, SlowSettings(keyframes=True, max_corrections=max_corrections))
    memory, sent, decisions, scores, queue = KeyframeMemory(), [], [], [], list(answers)
    while queue or memory.pending is not None:
        trace = system.begin()
        action, who = system.next_keyframe(_obs(), memory, lambda: queue.pop(0))
        memory.action = action
        sent.append((action, who))
        decisions.append(trace.decision)
        scores.append(dict(trace.scores))
    return sent, decisions, scores, memory


USB = [
    _keyframe([0.0, 0.0, 0.6], OPEN),  # approach
    _keyframe([0.0, 0.0, 0.7], OPEN),  # pre-grasp
    _keyframe([0.0, 0.0, 0.8], CLOSED),  # the grasp
    _keyframe([0.06, 0.0, 0.8], OPEN),  # the pull (released at its end)
    _keyframe([0.06, 0.0, 0.7], OPEN),  # retreat
]


def test_the_grasp_gets_the_experts_pre_grasp_grasp_and_pull_then_the_fast_keyframes_again():
    expert = _Expert()
    sent, decisions, scores, memory = _run(expert, USB)
    assert len(sent) == len(USB) + 1  # the pre-grasp spends one keyframe
    np.testing.assert_allclose(expert.asked[0][:3], [0.0, 0.0, 0.8])  # the fast grasp, in scene units
    pre, grasp, pull = (_scene(a) for a, _ in sent[2:5])
    np.testing.assert_allclose(grasp[:3], [0.0, 0.05, 0.8], atol=1e-9)  # the expert's grasp ...
    np.testing.assert_allclose(pre[:3], [0.0, 0.05, 0.8 - PRE_GRASP_DISTANCE], atol=1e-9)  # ... back along up
    np.testing.assert_allclose(pull[:3], [0.0, 0.05, 0.8 - expert.stroke], atol=1e-9)  # the expert's pull
    assert [a[9] for a, _ in sent[2:5]] == [OPEN, CLOSED, OPEN]  # open to arrive, close, the fast release
    np.testing.assert_allclose(sent[5][0], USB[4])  # after the release: the fast retreat as it is
    assert decisions[2:5] == [EXPERT_PRE_GRASP, EXPERT_GRASP, EXPERT_PULL]
    assert [who for _, who in sent] == ["fast", "fast", *["fast_then_experts"] * 3, "fast"]
    assert scores[2][GRASP_MOVE] == pytest.approx(0.05)
    assert memory.corrections == memory.spent == 1 and memory.offset is None and memory.held is None


def test_without_a_pull_direction_the_fast_keyframes_move_with_the_held_part():
    sent, decisions, _, _ = _run(_Expert(pull=False), USB)
    np.testing.assert_allclose(_scene(sent[4][0])[:3], [0.06, 0.05, 0.8], atol=1e-9)  # fast pull + offset
    assert decisions[4] == MOVED_WITH_PART
    np.testing.assert_allclose(sent[5][0], USB[4])


def test_no_grasp_found_sends_the_fast_grasp_and_push_tasks_are_left_alone():
    sent, decisions, _, _ = _run(_Expert(grasp=False), USB)
    assert len(sent) == len(USB) and decisions[2] == NO_GRASP
    for (action, _), fast in zip(sent, USB, strict=True):
        np.testing.assert_allclose(action, fast)
    push = [_keyframe([0.0, 0.0, 0.6], CLOSED), _keyframe([0.0, 0.0, 0.7], CLOSED)]  # closed from home on
    expert = _Expert()
    sent, _, _, _ = _run(expert, push)
    assert not expert.asked and all(who == "fast" for _, who in sent)


def test_max_corrections_caps_the_experts_grasps_and_a_stop_is_no_grasp():
    expert = _Expert()
    sent, _, _, _ = _run(expert, USB, max_corrections=0)
    assert not expert.asked and len(sent) == len(USB)
    stop = np.append(OFFSET, CLOSED)  # up exactly zero in scene units: the stop action
    sent, _, _, _ = _run(expert, [USB[0], stop])
    assert not expert.asked and sent[1][1] == "fast"
    from lerobot_scvla.policy.slow_system import EpisodeState

    with pytest.raises(ValueError, match="keyframe tasks"):  # not the attempt-based row
        KeyframeFastThenExperts(expert).step(_obs(), EpisodeState())


def _grasp_policy(log, answers, **config):
    """A tiny 7-DoF SC-VLA policy with the grasp expert (scripted) whose fast system answers ``answers``."""
    from lerobot.configs.types import FeatureType, PolicyFeature

    from lerobot_scvla.policy.modeling_scvla import SCVLAPolicy
    from tests.policy.conftest import small_config

    cfg = small_config(gripper_action=True, rollout_log=str(log), **config)
    cfg.experts.name = "grasp"
    cfg.input_features = {cfg.front_key: PolicyFeature(type=FeatureType.VISUAL, shape=(3, 32, 32))}
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(10,))}
    policy = SCVLAPolicy(cfg)
    assert isinstance(policy.slow_system.expert, GraspExpert)
    policy.slow_system.expert = _Expert()
    policy.fast_pose = lambda b, i, t, spent: answers.pop(0)
    policy.reset()
    return policy


def _send(policy, n, offset, scale):
    """The keyframes the policy sends at indices 0 .. n - 1 (pose normalization ``offset``, ``scale``)."""
    from lerobot_scvla import keys
    from lerobot_scvla.policy.processor_steps import POSE_OFFSET, POSE_SCALE

    sent = []
    for index in range(n):
        batch = {policy.config.front_key: torch.zeros(1, 3, 32, 32),
                 "task": ["take the usb stick out of the computer"],
                 keys.OBS_KEYFRAME_INDEX: torch.tensor([[float(index)]]),
                 POSE_OFFSET: torch.as_tensor(offset)[None].float(),
                 POSE_SCALE: torch.as_tensor(scale)[None].float()}  # fmt: skip
        sent.append(policy.select_action(batch)[0].double().numpy())
    return sent


def test_the_policy_builds_the_row_for_a_7dof_action_and_logs_its_keyframes(tmp_path):
    from lerobot_scvla.rollout_log import PolicyAttemptRecord, read_records

    log = tmp_path / "rollout.jsonl"
    pose = np.concatenate([np.zeros(3), UP, FORWARD])
    answers = [np.append(pose, OPEN), np.append(pose, CLOSED), np.append(pose, OPEN)]
    policy = _grasp_policy(log, answers, ablations={"slow_system": "fast_then_experts"})
    assert isinstance(policy.slow_system, KeyframeFastThenExperts)
    sent = _send(policy, 4, np.zeros(9), np.ones(9))
    assert [float(a[9]) for a in sent] == [OPEN, OPEN, CLOSED, OPEN]  # open, pre-grasp, grasp, pull
    records = [r for r in read_records(log) if isinstance(r, PolicyAttemptRecord)]
    assert [r.decision for r in records][1:] == [EXPERT_PRE_GRASP, EXPERT_GRASP, EXPERT_PULL]
    assert [c.expert for c in records[1].expert_calls] == ["grasp"]  # the grasp's call, on its pre-grasp


class _SlowModel:
    """A prompt model for the keyframe slow system: scripted detections in order, cause "gripper", and a
    corrected keyframe (bins) it answers with the gripper closed (or open)."""

    def __init__(self, detections, corrected_point, gripper="closed"):
        self.detections, self.asked = list(detections), []
        bins = pose_text.quantize(_keyframe(corrected_point, CLOSED)[:9])
        self.correction = [*map(str, bins), gripper]

    def ask(self, family, text, images, temperature=0.0):
        self.asked.append(family)
        values = {prompts.DETECT: [self.detections.pop(0) if self.detections else "yes"],
                  prompts.CAUSE: ["gripper"], prompts.CORRECT: self.correction}[family]  # fmt: skip
        return DecodeResult(" ".join(values), list(values), [], 1, 1, 0.0)


def _rejected_grasp(model, expert, correct_with="model", grasp_sent=True, rejected=USB[2]):
    """The slow system's decision after a keyframe (a grasp at (0, 0, 0.8)) it judges failed."""
    system = KeyframeSlowSystem(model, expert, SlowSettings(keyframes=True, correct_with=correct_with))
    memory = KeyframeMemory(front=torch.zeros(3, 8, 8), action=rejected, grasp_sent=grasp_sent)
    system.begin()
    obs = memory.observed(_obs(), torch.ones(3, 8, 8))
    return system.after_keyframe(obs, memory), memory, system.trace


def test_the_slow_system_places_a_rejected_grasps_correction_with_the_expert_at_the_models_orientation():
    expert, model = _Expert(), _SlowModel(["no"], [0.02, 0.0, 0.8])
    decision, memory, trace = _rejected_grasp(model, expert)
    assert model.asked == [prompts.DETECT, prompts.CAUSE, prompts.CORRECT]
    asked = expert.asked[0]  # the model's corrected keyframe, in scene units
    np.testing.assert_allclose(asked[:3], [0.02, 0.0, 0.8], atol=0.03)
    assert decision.reason == f"correction 1 (gripper); {EXPERT_PRE_GRASP}" and memory.corrections == 1
    assert memory.spent == 2  # the rejected grasp re-done, and the pre-grasp
    pre, grasp = _scene(decision.action), _scene(memory.pending)
    np.testing.assert_allclose(grasp[:3], asked[:3] + [0.0, 0.05, 0.0], atol=1e-9)  # the expert's point ...
    np.testing.assert_allclose(grasp[3:], asked[3:], atol=1e-9)  # ... at the model's orientation
    up = pose_lib.orthonormalize(grasp)[pose_lib.UP]  # the model's approach (its answer's bins)
    np.testing.assert_allclose(pre[:3], grasp[:3] - PRE_GRASP_DISTANCE * up, atol=1e-9)
    assert decision.action[9] == OPEN and memory.pending[9] == CLOSED and memory.held is not None
    assert trace.scores[GRASP_MOVE] == pytest.approx(0.05)


def test_a_correction_that_closes_the_gripper_a_rejected_open_keyframe_left_open_is_placed_too():
    expert, model = _Expert(), _SlowModel(["no"], [0.02, 0.0, 0.8])
    decision, memory, _ = _rejected_grasp(model, expert, grasp_sent=False, rejected=USB[1])  # a pre-grasp
    assert decision.reason.endswith(EXPERT_PRE_GRASP) and memory.pending is not None
    expert = _Expert()  # the candidate ablation places rejected grasps only: it has no grasp to start from
    model = _SlowModel(["no"], [0.02, 0.0, 0.8], "open")
    decision, _, _ = _rejected_grasp(model, expert, "candidate", grasp_sent=False, rejected=USB[1])
    assert not expert.asked and decision.reason == "correction 1 (gripper)"


class _NearExpert(_Expert):
    """A scripted grasp expert that finds a grasp (5 cm along +y) only within 12 cm of the part."""

    def propose(self, cause, obs, failed_pose, n):
        if np.linalg.norm(np.asarray(failed_pose)[:3] - [0.0, 0.0, 0.8]) > 0.12:
            self.asked.append(np.asarray(failed_pose).copy())
            return ExpertFeedback(np.zeros((0, 9)), np.zeros(0))
        return super().propose(cause, obs, failed_pose, n)


def test_where_the_expert_finds_no_grasp_near_the_models_point_it_searches_near_the_last_grasp():
    expert, model = _NearExpert(), _SlowModel(["no"], [0.3, 0.0, 0.8])  # the model's point 30 cm off
    system = KeyframeSlowSystem(model, expert, SlowSettings(keyframes=True))
    memory = KeyframeMemory(front=torch.zeros(3, 8, 8), action=USB[3], last_grasp=USB[2])  # after a pull
    system.begin()
    decision = system.after_keyframe(memory.observed(_obs(), torch.ones(3, 8, 8)), memory)
    assert decision.reason.endswith(EXPERT_PRE_GRASP) and len(expert.asked) == 2
    np.testing.assert_allclose(expert.asked[0][:3], [0.3, 0.0, 0.8], atol=0.03)  # the model's point first
    np.testing.assert_allclose(expert.asked[1][:3], [0.0, 0.0, 0.8], atol=1e-9)  # then the last grasp's
    np.testing.assert_allclose(expert.asked[1][3:], expert.asked[0][3:])  # at the model's orientation


def test_the_candidate_ablation_places_the_experts_grasp_near_the_rejected_one_without_the_model():
    expert, model = _Expert(), _SlowModel(["no"], [0.02, 0.0, 0.8])
    decision, memory, trace = _rejected_grasp(model, expert, correct_with="candidate")
    assert model.asked == [prompts.DETECT, prompts.CAUSE] and trace.answers[prompts.CORRECT] == "candidate"
    np.testing.assert_allclose(expert.asked[0][:3], [0.0, 0.0, 0.8])  # the rejected grasp
    np.testing.assert_allclose(_scene(memory.pending)[:3], [0.0, 0.05, 0.8], atol=1e-9)
    assert decision.reason.endswith(EXPERT_PRE_GRASP)


def test_the_models_correction_goes_as_it_is_when_it_is_no_grasp_or_the_expert_finds_none():
    for grasp_sent, gripper, expert in ((False, "closed", _Expert()), (True, "open", _Expert()),
                                        (True, "closed", _Expert(grasp=False))):  # fmt: skip
        model = _SlowModel(["no"], [0.02, 0.0, 0.8], gripper)
        decision, memory, _ = _rejected_grasp(model, expert, grasp_sent=grasp_sent)
        found_none = grasp_sent and gripper == "closed"  # the expert was asked and found none
        assert decision.reason == "correction 1 (gripper)" + (f"; {NO_GRASP_FOUND}" if found_none else "")
        assert memory.corrections == memory.spent == 1
        assert memory.pending is None and memory.offset is None
        np.testing.assert_allclose(_scene(decision.action)[:3], [0.02, 0.0, 0.8], atol=0.03)
        assert bool(expert.asked) == (grasp_sent and gripper == "closed")


def test_the_policys_slow_system_sends_the_experts_pre_grasp_grasp_and_pull_as_one_move(tmp_path):
    from lerobot_scvla.rollout_log import PolicyAttemptRecord, read_records

    log = tmp_path / "rollout.jsonl"
    answers = [USB[0], USB[2], USB[3], USB[4]]  # approach, grasp, pull (opens at its end), retreat
    policy = _grasp_policy(log, answers)
    assert isinstance(policy.slow_system, KeyframeSlowSystem)
    # after the approach: on track; after the grasp: failed; after the expert's pull: on track
    policy.slow_system.model = model = _SlowModel(["yes", "no", "yes"], [0.0, 0.0, 0.8])
    sent = _send(policy, 6, OFFSET, SCALE)
    assert [float(a[9]) for a in sent] == [OPEN, CLOSED, OPEN, CLOSED, OPEN, OPEN]
    records = [r for r in read_records(log) if isinstance(r, PolicyAttemptRecord)]
    decisions = [r.decision for r in records]
    assert decisions[2] == f"correction 1 (gripper); {EXPERT_PRE_GRASP}" and decisions[3] == EXPERT_GRASP
    assert decisions[4] == EXPERT_PULL and decisions[5] == "on track; fast keyframe"
    assert [r.system for r in records] == ["fast", "fast", "slow", "slow", "slow", "fast"]
    assert model.asked.count(prompts.DETECT) == 3  # none after the expert's pre-grasp and grasp
    np.testing.assert_allclose(_scene(sent[4])[:3], _scene(sent[3])[:3] - [0.0, 0.0, _Expert().stroke],
                               atol=1e-5)  # fmt: skip
