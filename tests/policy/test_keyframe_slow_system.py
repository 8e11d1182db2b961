"""The keyframe tasks' slow system: detection after every keyframe, then the cause and a new keyframe."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lerobot_scvla.experts.geometric import RepeatExpert
from lerobot_scvla.policy.decoding import DecodeResult
from lerobot_scvla.policy.keyframe_slow_system import ON_TRACK, KeyframeMemory, KeyframeSlowSystem
from lerobot_scvla.policy.slow_system import PoseNormalizer, SlowObservation, SlowSettings
from lerobot_scvla.policy.text import pose_text, prompts

CORRECTED_BINS = [5, -5, 10, 0, 0, 50, 50, 0, 0]


class _Family:
    """A prompt model with one scripted answer per family; it records the prompts and images it was asked."""

    def __init__(self, detect: str = "no", p: float = 0.9, cause: str = "gripper"):
        self.answers = {prompts.DETECT: ([detect], p), prompts.CAUSE: ([cause], 1.0),
                        prompts.CORRECT: ([*map(str, CORRECTED_BINS), "closed"], 1.0)}  # fmt: skip
        self.asked: list[tuple[str, str, list[str]]] = []

    def ask(self, family, text, images, temperature=0.0):
        values, p = self.answers[family]
        self.asked.append((family, text, [role for role, _ in images]))
        return DecodeResult(" ".join(values), list(values), [], 1, 1, float(np.log(p)))


def _obs() -> SlowObservation:
    images = {"front": torch.zeros(3, 8, 8), "end_state": torch.ones(3, 8, 8)}
    return SlowObservation("unplug the charger", images, np.zeros(9), PoseNormalizer(np.ones(9), np.zeros(9)))


def _system(model, **settings) -> KeyframeSlowSystem:
    return KeyframeSlowSystem(model, RepeatExpert(), SlowSettings(keyframes=True, **settings))


def test_a_rejected_keyframe_gets_its_cause_and_the_models_own_corrected_keyframe():
    model = _Family(detect="no", p=0.9, cause="gripper")
    system, memory = _system(model), KeyframeMemory()
    system.begin()
    decision = system.after_keyframe(_obs(), memory)
    np.testing.assert_allclose(decision.action, [*pose_text.dequantize(CORRECTED_BINS), -1.0])  # closed
    assert decision.reason == "correction 1 (gripper)" and memory.corrections == 1
    (d, detect_text, d_images), (c, cause_text, _), (k, correct_text, k_images) = model.asked
    assert (d, c, k) == (prompts.DETECT, prompts.CAUSE, prompts.CORRECT)
    assert "Can the robot still unplug the charger from here?" in detect_text
    assert "or the gripper?" in cause_text and "because of a gripper error" in correct_text
    assert d_images == ["front", "end_state"] and k_images == ["front", "end_state"]  # before and after it


def test_a_keyframe_on_track_leaves_the_next_one_to_the_fast_system_and_the_budget_caps_corrections():
    system = _system(_Family(detect="yes", p=0.8))
    system.begin()
    decision = system.after_keyframe(_obs(), KeyframeMemory())
    assert decision.action is None and decision.reason == ON_TRACK
    model = _Family(detect="no")
    capped = _system(model, max_corrections=1)
    memory = KeyframeMemory(corrections=1)
    assert capped.after_keyframe(_obs(), memory).action is None and not model.asked  # nothing asked


def test_prompts_quote_the_gripper_command_sent_when_the_checkpoint_was_trained_with_it():
    memory = KeyframeMemory(front=torch.zeros(3, 8, 8), action=np.append(np.zeros(9), -1.0))  # sent closed
    for quote in (True, False):
        model = _Family(detect="no", cause="position")
        system = _system(model, quote_gripper=quote)
        system.begin()
        obs = memory.observed(_obs(), torch.ones(3, 8, 8))
        assert obs.executed_gripper_open is False
        system.after_keyframe(obs, KeyframeMemory())
        texts = [text for _, text, _ in model.asked]
        assert len(texts) == 3 and all(("and the gripper is closed" in t) is quote for t in texts)


def test_the_settings_quote_the_gripper_only_for_a_checkpoint_trained_on_it():
    from lerobot.configs.types import FeatureType, PolicyFeature

    from lerobot_scvla import keys
    from tests.policy.conftest import small_config

    cfg = small_config(gripper_action=True)
    cfg.input_features = {cfg.front_key: PolicyFeature(type=FeatureType.VISUAL, shape=(3, 32, 32))}
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(10,))}
    assert not SlowSettings.from_config(cfg).quote_gripper  # an older keyframe checkpoint
    cfg.input_features[keys.ATTEMPT_GRIPPER] = PolicyFeature(type=FeatureType.STATE, shape=(1,))
    assert SlowSettings.from_config(cfg).quote_gripper


def test_an_unanswered_cause_is_corrected_as_a_position_error():
    model = _Family(detect="no", cause="both")
    system = _system(model)
    system.begin()
    assert system.after_keyframe(_obs(), KeyframeMemory()).reason == "correction 1 (both)"
    assert "because of a position error" in model.asked[-1][1]


def test_the_policy_checks_each_keyframe_after_it_ran_and_spends_the_budget_on_corrections(tmp_path):
    from lerobot.configs.types import FeatureType, PolicyFeature

    from lerobot_scvla import keys
    from lerobot_scvla.policy.modeling_scvla import SCVLAPolicy
    from lerobot_scvla.policy.processor_steps import POSE_OFFSET, POSE_SCALE
    from tests.policy.conftest import small_config

    log = tmp_path / "rollout.jsonl"
    cfg = small_config(gripper_action=True, slow={"max_corrections": 1}, rollout_log=str(log))
    cfg.input_features = {cfg.front_key: PolicyFeature(type=FeatureType.VISUAL, shape=(3, 32, 32))}
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(10,))}
    policy = SCVLAPolicy(cfg)
    assert isinstance(policy.slow_system, KeyframeSlowSystem)  # a 7-DoF action: the keyframe one
    model = _Family(detect="no", cause="position")
    fast_calls = []
    policy.slow_system = KeyframeSlowSystem(model, RepeatExpert(), SlowSettings.from_config(cfg))
    policy.fast_pose = lambda b, i, t, spent: fast_calls.append((i, spent)) or np.append(np.zeros(9), 1.0)
    policy.reset()

    def batch(index: int, shade: float) -> dict:
        return {cfg.front_key: torch.full((1, 3, 32, 32), shade), "task": ["unplug the charger"],
                keys.OBS_KEYFRAME_INDEX: torch.tensor([[float(index)]]),
                POSE_OFFSET: torch.zeros(1, 9), POSE_SCALE: torch.ones(1, 9)}  # fmt: skip

    first = policy.select_action(batch(0, 0.1))  # keyframe 0: the fast system, nothing to check yet
    assert fast_calls == [(0, 0)] and not model.asked and float(first[0, 9]) == 1.0
    second = policy.select_action(batch(1, 0.2))  # keyframe 0 rejected: the corrected keyframe
    np.testing.assert_allclose(second[0, :9].numpy(), pose_text.dequantize(CORRECTED_BINS), atol=1e-6)
    assert float(second[0, 9]) == -1.0 and fast_calls == [(0, 0)]
    front_seen = [images for family, _, images in model.asked if family == prompts.DETECT]
    assert front_seen == [["front", "end_state"]]
    policy.select_action(batch(2, 0.3))  # the budget (1) is spent: the fast system, no detection asked
    assert fast_calls == [(0, 0), (0, 1)] and len(model.asked) == 3  # told the one keyframe spent
    policy.select_action(batch(0, 0.4))  # a new episode: memory and budget start again
    assert fast_calls == [(0, 0), (0, 1), (0, 0)]
    policy.select_action(batch(1, 0.5))
    assert len(model.asked) == 6
    from lerobot_scvla.rollout_log import PolicyAttemptRecord, read_records

    records = [r for r in read_records(log) if isinstance(r, PolicyAttemptRecord)]
    assert [(r.attempt, r.system) for r in records] == [(0, "fast"), (1, "slow"), (2, "fast"), (0, "fast"),
                                                        (1, "slow")]  # fmt: skip
    assert records[1].decision == "correction 1 (position)"


def test_keyframe_tasks_refuse_another_slow_system():
    from lerobot.configs.types import FeatureType, PolicyFeature

    from lerobot_scvla import keys
    from lerobot_scvla.policy.modeling_scvla import SCVLAPolicy
    from lerobot_scvla.policy.processor_steps import POSE_OFFSET, POSE_SCALE
    from tests.policy.conftest import small_config

    cfg = small_config(gripper_action=True, ablations={"slow_system": "fast_resample"})
    cfg.input_features = {cfg.front_key: PolicyFeature(type=FeatureType.VISUAL, shape=(3, 32, 32))}
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(10,))}
    policy = SCVLAPolicy(cfg)
    policy.fast_pose = lambda batch, i, trace, spent: np.append(np.zeros(9), 1.0)
    policy.reset()
    batch = {cfg.front_key: torch.zeros(1, 3, 32, 32), "task": ["close the box"],
             POSE_OFFSET: torch.zeros(1, 9), POSE_SCALE: torch.ones(1, 9)}  # fmt: skip
    policy.select_action({**batch, keys.OBS_KEYFRAME_INDEX: torch.tensor([[0.0]])})
    with pytest.raises(ValueError, match="slow_system=model"):
        policy.select_action({**batch, keys.OBS_KEYFRAME_INDEX: torch.tensor([[1.0]])})


def test_the_keyframe_fault_frame_renders_detection_cause_and_correction():
    from lerobot.processor import TransitionKey

    from lerobot_scvla import keys
    from lerobot_scvla.policy.processor_steps import ATTEMPT_POSE_NORMALIZED, PROMPTS, PromptStep

    attempt = torch.linspace(-0.5, 0.5, 9)[None].repeat(3, 1)
    action = torch.cat([torch.zeros(3, 9), torch.tensor([[1.0], [-1.0], [-1.0]])], dim=1)
    transition = {
        TransitionKey.OBSERVATION: {ATTEMPT_POSE_NORMALIZED: attempt, keys.END_STATE: torch.zeros(3, 3, 8, 8),
                                    keys.ATTEMPT_SUCCESS: torch.tensor([[1], [0], [0]]),
                                    keys.ATTEMPT_CAUSE: torch.tensor([[0], [5], [1]])},
        TransitionKey.ACTION: action,
        TransitionKey.COMPLEMENTARY_DATA: {"task": ["close the box"] * 3},
    }  # fmt: skip
    step = PromptStep()
    rendered = step(transition)[TransitionKey.COMPLEMENTARY_DATA][PROMPTS]
    assert step.keyframes and step.get_config()["keyframes"]  # a 10-float action turns it on
    done, gripper, position = rendered
    assert done[prompts.DETECT]["answer"] == ["yes"] and prompts.CORRECT not in done
    assert "Can the robot still close the box from here?" in done[prompts.DETECT]["text"]
    assert gripper[prompts.DETECT]["answer"] == ["no"] and gripper[prompts.CAUSE]["answer"] == ["gripper"]
    assert gripper[prompts.CORRECT]["answer"][-1] == "closed"  # the demonstrator's keyframe, 7-DoF
    assert "because of a gripper error" in gripper[prompts.CORRECT]["text"]
    assert position[prompts.CAUSE]["answer"] == ["position"]
    assert all("gripper is" not in r[f]["text"] for r in rendered for f in r)  # no gripper column: unquoted
    obs = transition[TransitionKey.OBSERVATION]
    obs[keys.ATTEMPT_GRIPPER] = torch.tensor([[1.0], [1.0], [0.0]])  # sent: open, open (missed), closed
    done, gripper, position = PromptStep()(transition)[TransitionKey.COMPLEMENTARY_DATA][PROMPTS]
    assert "and the gripper is open. Can the robot" in done[prompts.DETECT]["text"]
    assert "and the gripper is open. It put the task off track" in gripper[prompts.CAUSE]["text"]
    assert "and the gripper is closed put the task off track" in position[prompts.CORRECT]["text"]


def test_the_rollout_log_names_a_keyframe_records_task_and_seed(tmp_path):
    from lerobot_scvla import keys
    from lerobot_scvla.policy.rollout_logging import PolicyRolloutLog, scene_category
    from lerobot_scvla.policy.slow_system import SlowTrace
    from lerobot_scvla.rollout_log import PolicyAttemptRecord, read_records
    from lerobot_scvla.sim.keyframe_tasks.tasks import TASK_NAMES

    batch = {keys.OBS_KEYFRAME_TASK: torch.tensor([[1.0]]), keys.OBS_KEYFRAME_SEED: torch.tensor([[1e6 + 3]])}
    assert scene_category(batch, 0) == TASK_NAMES[1] and scene_category({}, 0) == ""
    log = PolicyRolloutLog(str(tmp_path / "log.jsonl"))
    log.record(batch, 0, 2, "slow", SlowTrace(), np.append(np.ones(9), -1.0), 0.1)  # a 7-DoF action
    (record,) = [r for r in read_records(tmp_path / "log.jsonl") if isinstance(r, PolicyAttemptRecord)]
    assert (record.scene_index, record.attempt, record.category) == (1_000_003, 2, TASK_NAMES[1])
    assert record.pose == [1.0] * 9


def test_the_keyframe_fast_prompt_names_the_plan_step_once_trained_with_it():
    from lerobot.processor import TransitionKey

    from lerobot_scvla import keys
    from lerobot_scvla.policy.modeling_scvla import SCVLAPolicy
    from lerobot_scvla.policy.processor_steps import PROMPTS, PromptStep

    def transition(index, action=True):
        obs = {keys.FRONT: torch.zeros(1, 3, 8, 8)}
        if index is not None:
            obs[keys.OBS_KEYFRAME_INDEX] = torch.tensor([[float(index)]])
        return {TransitionKey.OBSERVATION: obs, TransitionKey.COMPLEMENTARY_DATA: {"task": ["close the box"]},
                **({TransitionKey.ACTION: torch.zeros(1, 10)} if action else {})}  # fmt: skip

    def fast(step, t):
        return step(t)[TransitionKey.COMPLEMENTARY_DATA][PROMPTS][0][prompts.FAST]

    trained_without = PromptStep()
    assert fast(trained_without, transition(None))["text"] == prompts.render_fast_prompt("close the box")
    env = fast(trained_without, transition(2, action=False))  # the env observes the index: the paper's prompt
    assert env["step"] is None and "keyframe" not in env["text"] and not trained_without.keyframe_steps
    step = PromptStep()
    trained = fast(step, transition(2))  # a keyframe dataset with the column turns it on
    assert step.keyframe_steps and step.get_config()["keyframe_steps"]
    third = "Predict the contact point and orientation of the third keyframe for close the box."
    assert trained["text"] == third
    assert fast(step, transition(0, action=False))["step"] == 0
    ablated = PromptStep(step_prompts=False)  # --policy.ablations.keyframe_step=false: the paper's prompt
    assert fast(ablated, transition(2))["step"] is None and not ablated.keyframe_steps
    with pytest.raises(ValueError, match="observation.keyframe.index"):
        step(transition(None, action=False))
    assert prompts.render_fast_prompt("close the box", 99).endswith("twentieth keyframe for close the box.")
    with pytest.raises(ValueError, match="0 or more"):
        prompts.render_fast_prompt("close the box", -1)
    # the policy names the plan's step: the env's index less the keyframes its corrections spent
    entry = {"text": trained["text"], "step": 2, "prompt_ids": [1, 2]}
    batch = {PROMPTS: [{prompts.FAST: entry}], "task": ["close the box"]}
    policy = SCVLAPolicy.__new__(SCVLAPolicy)
    policy.check_tokenized = lambda batch: None
    assert SCVLAPolicy._fast_prompt(policy, batch, 0) == (trained["text"], [1, 2])
    text, ids = SCVLAPolicy._fast_prompt(policy, batch, 0, spent=1)
    assert ids is None and text == prompts.render_fast_prompt("close the box", 1)
