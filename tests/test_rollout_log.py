import pytest

from lerobot_scvla.rollout_log import (
    EnvAttemptRecord,
    ExpertCall,
    PolicyAttemptRecord,
    append_record,
    join_records,
    read_records,
)


def env_rec(scene: int, attempt: int, success: bool) -> EnvAttemptRecord:
    return EnvAttemptRecord(scene, attempt, "Box", "test", 0, [0.0] * 9, success, "none", 0.2)


def test_write_read_join(tmp_path):
    path = tmp_path / "log.jsonl"
    append_record(path, env_rec(1, 0, False))
    append_record(
        path, PolicyAttemptRecord(1, 0, "fast", {"fast": "Predict ..."}, {"fast": "The contact ..."})
    )
    append_record(path, env_rec(1, 1, True))
    call = ExpertCall("position", [[0.0] * 9], [0.9], "offline-rule", 0.01)
    append_record(path, PolicyAttemptRecord(1, 1, "slow", expert_calls=[call]))
    append_record(path, env_rec(0, 0, True))
    joined = join_records(read_records(path))
    assert [(j.scene_index, j.attempt) for j in joined] == [(0, 0), (1, 0), (1, 1)]
    assert joined[0].policy is None and joined[0].env.success
    assert joined[2].policy.expert_calls[0].answered_by == "offline-rule"
    assert joined[1].policy.answers["fast"].startswith("The contact")


def test_torn_last_line_is_skipped_but_not_a_middle_one(tmp_path):
    path = tmp_path / "log.jsonl"
    append_record(path, env_rec(0, 0, True))
    with open(path, "a") as f:
        f.write('{"kind": "env", "scene_in')
    assert len(list(read_records(path))) == 1
    with open(path, "a") as f:
        f.write("\n")
    append_record(path, env_rec(1, 0, True))
    with pytest.raises(ValueError, match="not a JSON line"):
        list(read_records(path))


def test_policy_records_join_their_own_category(tmp_path):
    """Two categories share scene index 2: each episode gets only its own policy records."""
    from lerobot_scvla.rollout_log import EnvAttemptRecord, PolicyAttemptRecord, append_record
    from lerobot_scvla.viz.log_rollout import select_attempts

    env_log, policy_log = tmp_path / "env.jsonl", tmp_path / "policy.jsonl"
    for category, attempts in (("Box", 2), ("Laptop", 1)):
        for a in range(attempts):
            append_record(
                env_log,
                EnvAttemptRecord(
                    2, a, category, "test", 0, [0.0] * 9, a == attempts - 1, "none", 0.2, False, "t"
                ),
            )
            append_record(
                policy_log, PolicyAttemptRecord(2, a, "fast" if a == 0 else "slow", category=category)
            )
    joined, notes = select_attempts(env_log, policy_log, 2, "Laptop")
    assert [(j.attempt, j.policy.category) for j in joined] == [(0, "Laptop")] and not notes
    joined, _ = select_attempts(env_log, policy_log, 2, "Box")
    assert [j.policy.system for j in joined] == ["fast", "slow"]
