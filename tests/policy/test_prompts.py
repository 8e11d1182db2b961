import inspect

import numpy as np
import pytest

from lerobot_scvla.policy.text import pose_text, prompts
from lerobot_scvla.schema import FailureCause


def test_fast_prompt_is_the_papers():
    assert prompts.render_fast_prompt("open the drawer") == (
        "Predict the contact point and orientation for open the drawer."
    )
    assert prompts.render_answer(prompts.FAST, prompts.pose_answer([1, -2, 3, 4, 5, 6, 7, 8, 9])) == (
        "The contact point is [1, -2, 3], the gripper up 3D direction is [4, 5, 6], "
        "and the gripper forward 3D direction is [7, 8, 9]."
    )


def test_detection_question_follows_the_task():
    text = prompts.render_detect_prompt("open the drawer", [0] * 9)
    assert text.endswith("Is the drawer open? Please answer yes or no.")
    assert "contact point is [0, 0, 0]" in text
    assert prompts.task_question("close the door") == "Is the door closed?"
    assert prompts.task_question("wiggle it") == "Is the task wiggle it done?"


def test_each_family_sees_only_its_inputs():
    params = {
        name: list(inspect.signature(fn).parameters)
        for name, fn in {
            prompts.FAST: prompts.render_fast_prompt,
            prompts.DETECT: prompts.render_detect_prompt,
            prompts.CAUSE: prompts.render_cause_prompt,
            prompts.CORRECT: prompts.render_correct_prompt,
        }.items()
    }
    assert params[prompts.FAST] == ["task", "step"]  # step: the keyframe's place in the plan (keyframe tasks)
    # keyframe: which question; gripper_open: the keyframe's gripper command the policy sent
    assert params[prompts.DETECT] == ["task", "executed_bins", "keyframe", "gripper_open"]
    # surface_bins: the surface at the executed contact (--policy.ablations.cause_surface), off by default
    assert params[prompts.CAUSE] == ["task", "executed_bins", "keyframe", "gripper_open", "surface_bins"]
    assert params[prompts.CORRECT] == ["task", "failed_bins", "cause", "candidate_bins"]
    keyframe_correct = list(inspect.signature(prompts.render_keyframe_correct_prompt).parameters)
    assert keyframe_correct == ["task", "failed_bins", "cause", "gripper_open"]
    assert prompts.FAMILY_IMAGES[prompts.FAST] == ("front",)
    assert prompts.FAMILY_IMAGES[prompts.CORRECT] == ("front",)
    assert set(prompts.FAMILY_IMAGES[prompts.DETECT]) == {"front", "end_state"}
    # keyframe tasks restore nothing: the correction also sees where the failed keyframe left things
    assert prompts.family_image_roles(prompts.CORRECT, keyframes=True) == ("front", "end_state")
    assert prompts.family_image_roles(prompts.CORRECT) == ("front",)
    for family in (prompts.FAST, prompts.DETECT, prompts.CAUSE):
        assert prompts.family_image_roles(family, True) == prompts.family_image_roles(family)


def test_prompts_render_from_numbers_and_quote_bins_like_answers():
    bins = pose_text.quantize(np.linspace(-1, 1, 9))
    failed = prompts.render_correct_prompt("open the lid", bins, FailureCause.ROTATION, bins[::-1])
    assert pose_text.render_pose_phrase(bins) in failed
    assert pose_text.render_pose_phrase(bins[::-1]) in failed
    assert "a rotation error" in failed and "rotation expert" in failed
    assert prompts.render_answer(prompts.FAST, prompts.pose_answer(bins)).removeprefix("The ").removesuffix(
        "."
    ) == pose_text.render_pose_phrase(bins)


def test_cause_answers_exclude_other():
    assert prompts.cause_answer(2) == ["rotation"]
    assert prompts.cause_answer("both") == ["both"]
    with pytest.raises(ValueError, match="not one the model answers"):
        prompts.cause_answer(FailureCause.OTHER)
    with pytest.raises(ValueError):
        prompts.render_correct_prompt("open the lid", [0] * 9, FailureCause.OTHER, [0] * 9)
    assert prompts.parse_cause("position") is FailureCause.POSITION
    assert prompts.parse_detect("yes") and not prompts.parse_detect("no")


def test_bad_inputs_are_named():
    with pytest.raises(ValueError, match="9 bins"):
        prompts.render_detect_prompt("open the drawer", [0] * 8)
    with pytest.raises(ValueError, match="empty"):
        prompts.render_fast_prompt("  ")


def test_keyframe_prompts_ask_whether_the_task_can_still_finish_and_take_the_gripper_cause():
    bins = pose_text.quantize(np.linspace(-1, 1, 9))
    detect = prompts.render_detect_prompt("close the box", bins, keyframe=True)
    assert "Can the robot still close the box from here?" in detect
    assert "Is the box closed?" in prompts.render_detect_prompt("close the box", bins)
    cause = prompts.render_cause_prompt("close the box", bins, keyframe=True)
    assert "position, rotation, or gripper" in cause
    assert prompts.cause_answer(FailureCause.GRIPPER, keyframe=True) == ["gripper"]
    assert prompts.parse_cause("gripper", keyframe=True) is FailureCause.GRIPPER
    with pytest.raises(ValueError, match="gripper"):
        prompts.cause_answer(FailureCause.GRIPPER)  # not a cause of the articulated tasks
    with pytest.raises(ValueError, match="both"):
        prompts.cause_answer(FailureCause.BOTH, keyframe=True)  # a keyframe fault is one at a time
    correct = prompts.render_keyframe_correct_prompt("unplug the charger", bins, FailureCause.GRIPPER)
    assert "because of a gripper error" in correct and pose_text.render_pose_phrase(bins) in correct
    assert "expert" not in correct
    grammars = prompts.family_grammars(with_gripper=True)
    assert grammars[prompts.CAUSE].slots[0].options == ("position", "rotation", "gripper")
    assert prompts.family_grammars()[prompts.CAUSE].slots[0].options == ("position", "rotation", "both")


def test_keyframe_prompts_quote_the_executed_gripper_command_in_the_answers_words():
    bins = pose_text.quantize(np.linspace(-1, 1, 9))
    closed = prompts.render_cause_prompt("unplug the charger", bins, keyframe=True, gripper_open=False)
    assert "and the gripper is closed. It put the task off track." in closed
    opened = prompts.render_detect_prompt("unplug the charger", bins, keyframe=True, gripper_open=True)
    assert "and the gripper is open. Can the robot" in opened
    correct = prompts.render_keyframe_correct_prompt(
        "unplug the charger", bins, "position", gripper_open=False
    )
    assert "and the gripper is closed put the task off track because of a position error" in correct
    # the quoted keyframe reads like the 7-DoF answer; without the command the prompt is as before
    answer = pose_text.POSE_GRIPPER_ANSWER_GRAMMAR.render([*map(str, bins), "closed"])
    assert answer.removeprefix("The ").removesuffix(".") in closed
    assert "gripper is" not in prompts.render_cause_prompt("unplug the charger", bins, keyframe=True)
