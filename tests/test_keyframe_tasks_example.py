"""``examples/keyframe_tasks.py``: the figures it reads from an SC-VLA row's rollout log."""

from __future__ import annotations

import numpy as np

from lerobot_scvla.policy.slow_system import DETECT_SCORE
from lerobot_scvla.rollout_log import PolicyAttemptRecord, append_record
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
        system = "slow" if k == 2 else "fast"
        append_record(
            log, PolicyAttemptRecord(seed, k, system, scores=scores, pose=pose.tolist(), category=task)
        )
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
