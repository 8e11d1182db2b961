"""What the corrections were, read from rollout logs: distances to the failed pose and to the candidates."""

from __future__ import annotations

import pytest

from lerobot_scvla.correction_figures import correction_figures, correction_records, paired_first_corrections
from lerobot_scvla.rollout_log import EnvAttemptRecord, ExpertCall, PolicyAttemptRecord, append_record

FAILED = [0.3, 0.4, 4.8, 0, 0, 1, 1, 0, 0]
CANDIDATE = [-0.3, -0.3, 4.2, 0, 0, 1, 1, 0, 0]


def _episode(policy_log, env_log, scene: int, corrected: list[list[float]], successes: list[bool]) -> None:
    """A fast pose that failed, then one correction per pose in ``corrected`` (the env's outcomes given)."""
    append_record(
        policy_log, PolicyAttemptRecord(scene, 0, "fast", decision="fast pose", pose=FAILED, category="Box")
    )
    append_record(env_log, EnvAttemptRecord(scene, 0, "Box", "test", 0, FAILED, False, "both", 0.0))
    for k, (pose, ok) in enumerate(zip(corrected, successes, strict=True), start=1):
        calls = [ExpertCall("position", candidates=[CANDIDATE], scores=[0.9])] if k == 1 else []
        append_record(policy_log, PolicyAttemptRecord(
            scene, k, "slow", expert_calls=calls, decision=f"correction {k}", pose=pose, category="Box"
        ))  # fmt: skip
        append_record(
            env_log, EnvAttemptRecord(scene, k, "Box", "test", 0, pose, ok, "none" if ok else "both", 0.0)
        )


def test_corrections_are_placed_against_the_failed_pose_and_the_candidates(tmp_path):
    policy, env = tmp_path / "policy.jsonl", tmp_path / "env.jsonl"
    near_failed = [0.31, 0.4, 4.8, 0, 0, 1, 1, 0, 0]
    between = [0.0, 0.05, 4.5, 0, 0, 1, 1, 0, 0]
    _episode(policy, env, 0, [near_failed, CANDIDATE], [False, True])
    _episode(policy, env, 1, [between], [False])
    rows = correction_records(policy, env)
    assert [(r["scene_index"], r["attempt"], r["success"]) for r in rows] == [
        (0, 1, False),
        (0, 2, True),
        (1, 1, False),
    ]
    assert rows[0]["to_failed"] == pytest.approx(0.01) and rows[1]["to_candidate"] == pytest.approx(0.0)
    figures = correction_figures(policy, env)
    assert figures["tried"] == 3 and figures["succeeded"] == 1
    assert figures["point_is_the_failed_point"] == pytest.approx(1 / 3, abs=1e-4)
    assert figures["point_is_a_candidate"] == pytest.approx(1 / 3, abs=1e-4)
    assert figures["point_differs_from_every_candidate"] == pytest.approx(2 / 3, abs=1e-4)
    assert figures["point_nearer_the_failed_than_every_candidate"] == pytest.approx(1 / 3, abs=1e-4)
    (tmp_path / "none.jsonl").write_text("")
    assert correction_figures(tmp_path / "none.jsonl", env) == {"tried": 0}


def test_first_corrections_are_paired_by_scene(tmp_path):
    model = (tmp_path / "m_policy.jsonl", tmp_path / "m_env.jsonl")
    cand = (tmp_path / "c_policy.jsonl", tmp_path / "c_env.jsonl")
    for scene, (m_ok, c_ok) in enumerate([(False, True), (False, True), (True, False), (False, False)]):
        _episode(*model, scene, [FAILED], [m_ok])
        _episode(*cand, scene, [CANDIDATE], [c_ok])
    _episode(*cand, 9, [CANDIDATE], [True])  # a scene only one run corrected is not paired
    pairs = paired_first_corrections(model[1], cand[1])
    assert pairs == {"both succeeded": 0, "model only": 1, "candidate only": 2, "both failed": 1}
