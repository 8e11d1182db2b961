"""``examples/keyframe_tasks.py``: the figures it reads from an SC-VLA row's rollout log."""

from __future__ import annotations

import numpy as np

from lerobot_scvla.policy.slow_system import DETECT_SCORE
from lerobot_scvla.rollout_log import CORRECTION, PolicyAttemptRecord, append_record
from lerobot_scvla.sim.keyframe_tasks.codec import encode_keyframe
from lerobot_scvla.sim.keyframe_tasks.keyframe_world import demonstrator_keyframes
from lerobot_scvla.sim.keyframe_tasks.visuals import front_camera_matrices
from tests.conftest import load_example


def test_rollout_figures_measure_keyframes_against_the_demonstrator_and_count_rejections(tmp_path):
    example = load_example("keyframe_tasks")
    log = tmp_path / "rollout.jsonl"
    task, seed = "take_usb_out", 1_000_000
    _, ext = front_camera_matrices(64, task)
    plan = [encode_keyframe(k, "camera", ext) for k in demonstrator_keyframes(task, seed)]
    offsets = [0.0, 0.04, 0.02]  # metres off along x at keyframes 0, 1, 2
    for k, dx in enumerate(offsets):
        pose = plan[k][:9].astype(float) + np.array([dx, 0, 0, 0, 0, 0, 0, 0, 0])
        scores = {} if k == 0 else {DETECT_SCORE: 0.2 if k == 1 else 0.9}
        system, decision = ("slow", f"{CORRECTION} 1 (position)") if k == 2 else ("fast", "on track")
        append_record(log, PolicyAttemptRecord(seed, k, system, scores=scores, decision=decision,
                                               pose=pose.tolist(), category=task))  # fmt: skip
    figures = example.rollout_figures(log, n_episodes=1, image_size=64)
    assert figures["keyframes_per_episode"] == 3 and figures["detections_per_episode"] == 2
    assert figures["corrections_per_episode"] == 1
    row = figures["per_task"][task]
    assert row["keyframe_error_cm_median"] == 2.0  # median of 0, 4 and 2 cm
    assert row["rejected"] == 0.5 and row["corrections"] == 1
    # the correction at keyframe 2 stands in for the rejected keyframe 1 (4 cm off the demonstrator's)
    corrected = np.linalg.norm(plan[2][:3] + [0.02, 0, 0] - plan[1][:3])
    assert row["first_correction"] == {"n": 1, "rejected_cm_median": 4.0,
                                       "corrected_cm_median": round(100 * corrected, 1),
                                       "closer": float(corrected < 0.04)}  # fmt: skip
    assert set(figures["per_task"]) == {task}


def test_expert_figures_count_the_grasp_experts_grasps_and_pulls(tmp_path):
    from lerobot_scvla.policy.keyframe_experts import (
        NO_GRASP,
    )
    from lerobot_scvla.policy.keyframe_grasping import (
        EXPERT_GRASP,
        EXPERT_PRE_GRASP,
        EXPERT_PULL,
        GRASP_MOVE,
        PULL_AIMED,
    )
    from lerobot_scvla.policy.keyframe_slow_system import NO_GRASP_FOUND
    from lerobot_scvla.rollout_log import ExpertCall

    example = load_example("keyframe_tasks")
    log = tmp_path / "rollout.jsonl"
    task = "take_usb_out"
    _, ext = front_camera_matrices(64, task)

    def record(seed, k, decision, dx=0.0, scores=None, calls=()):
        plan = [encode_keyframe(f, "camera", ext) for f in demonstrator_keyframes(task, seed)]
        grasp = next(i for i, f in enumerate(demonstrator_keyframes(task, seed)) if f.label == "grasp")
        pose = plan[grasp][:9].astype(float) + np.array([dx, 0, 0, 0, 0, 0, 0, 0, 0])
        append_record(log, PolicyAttemptRecord(seed, k, "fast_then_experts", expert_calls=list(calls),
                                               scores=scores or {}, decision=decision, pose=pose.tolist(),
                                               category=task))  # fmt: skip

    call = ExpertCall(expert="grasp", candidates=[], scores=[], answered_by="grasp", seconds=0.25)
    record(1_000_000, 2, EXPERT_PRE_GRASP, scores={GRASP_MOVE: 0.08, PULL_AIMED: 1.0}, calls=[call])
    record(1_000_000, 3, EXPERT_GRASP, dx=0.01)
    record(1_000_000, 4, EXPERT_PULL)
    record(1_000_001, 2, EXPERT_PRE_GRASP, scores={GRASP_MOVE: 0.04, PULL_AIMED: 0.0}, calls=[call])
    record(1_000_001, 3, EXPERT_GRASP, dx=0.03)
    record(1_000_002, 2, NO_GRASP, calls=[call])
    record(1_000_003, 3, f"correction 1 (gripper); {NO_GRASP_FOUND}", calls=[call])  # the slow system's
    record(1_000_003, 5, f"on track; {EXPERT_PULL}")
    figures = example.expert_figures(log, image_size=64)
    assert figures == {task: {"grasps_placed": 2, "no_grasp_found": 2, "pulls_aimed": 2,
                              "no_pull_direction": 1, "grasp_moved_cm_median": 6.0,
                              "grasp_error_cm_median": 2.0, "expert_seconds_median": 0.25}}  # fmt: skip
