from pathlib import Path

from lerobot_scvla.eval_runner import EvalResult, format_table, policy_log_figures
from lerobot_scvla.rollout_log import DETECTED_SUCCESS, ExpertCall, PolicyAttemptRecord, append_record


def _call(expert: str) -> ExpertCall:
    return ExpertCall(expert=expert, candidates=[[0.0] * 9], scores=[1.0], answered_by="test", seconds=0.01)


def test_policy_log_figures_count_calls_and_detections(tmp_path):
    log = tmp_path / "policy.jsonl"
    detect = {"detect": "did it work"}
    for record in (
        PolicyAttemptRecord(0, 0, "fast", decision="fast pose", seconds=0.04),
        PolicyAttemptRecord(
            0, 1, "slow", prompts=detect, expert_calls=[_call("position"), _call("reasoning")],
            decision="correction 1", seconds=0.08,
        ),
        PolicyAttemptRecord(1, 0, "fast", decision="fast pose", seconds=0.04),
        PolicyAttemptRecord(1, 1, "stop", prompts=detect, decision=DETECTED_SUCCESS, seconds=0.02),
    ):  # fmt: skip
        append_record(log, record)
    figures = policy_log_figures(log)
    assert figures["detection_after_failures"] == {"asked": 2, "said_not_done": 0.5}
    assert figures["expert_calls_per_episode"] == 1.0
    assert figures["expert_calls_per_episode_by_expert"] == {"position": 0.5, "reasoning": 0.5}
    assert figures["ms_per_decision"] == {"fast": 40.0, "slow": 80.0, "stop": 20.0}


def test_format_table_fits_long_names():
    def result(name: str, success: float) -> EvalResult:
        return EvalResult(name, [], Path("."), Path("env.jsonl"), {"Box": success}, 10, success, 10, 1.0)

    short, long = result("Fast", 0.25), result("Fast+Slow x5 (both experts)", 0.5)
    lines = format_table([short, long]).splitlines()
    assert len({line.index("%") for line in lines[1:]}) == 1  # the success column lines up
