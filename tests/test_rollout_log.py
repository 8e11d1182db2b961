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
