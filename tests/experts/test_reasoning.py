"""The reasoning expert against a stand-in OpenAI-compatible server on loopback, and its offline rule."""

import base64
import json
import logging
import time

import numpy as np
import pytest

from tests.experts.conftest import KEY_ENV, SECRET_KEY, plane_view


def _points(n: int = 4):
    from lerobot_scvla.experts.position import ContactPoints

    view, _ = plane_view([0.1, 0.1, -1.0], size=32, region=(8, 20, 8, 20))
    pixels = np.array([[10, 10], [20, 12], [5, 25], [15, 18], [25, 25]][:n])
    scores = np.linspace(0.9, 0.5, n)
    heat = np.zeros((32, 32), dtype=np.float32)
    return view, ContactPoints(pixels, view.points[pixels[:, 1], pixels[:, 0]], scores, heat)


def _expert(base_url: str = "", flat_weight: float = 0.0, **endpoint):
    from lerobot_scvla.experts.chat import ChatEndpointConfig
    from lerobot_scvla.experts.reasoning import ReasoningExpert, ReasoningExpertConfig

    defaults = {"model": "stand-in-vlm", "api_key_env": KEY_ENV, "timeout_s": 5.0, "retry_backoff_s": 0.0}
    cfg = ChatEndpointConfig(base_url=base_url, **{**defaults, **endpoint})
    return ReasoningExpert(ReasoningExpertConfig(endpoint=cfg, image_size=128, flat_weight=flat_weight))


def test_question_and_parsing():
    from lerobot_scvla.experts.reasoning import parse_selection, reasoning_question, task_verb

    assert task_verb("open the drawer") == "open" and task_verb("lift the seat") == "lift"
    assert reasoning_question("open the drawer", 2).startswith(
        "Which of the contact points shown in the image can open the object? Please select 2 points."
    )
    assert "Please select 1 point." in reasoning_question("close the door", 1)
    assert "can close the object" in reasoning_question("close the door", 1)
    assert parse_selection("Points 2 and 5.", 5) == [1, 4]
    assert parse_selection("3, 3, 1", 4) == [2, 0]
    assert parse_selection("0, 9, 12", 8) == []
    assert parse_selection("none of them", 8) == []


def test_correct_answer_from_the_endpoint(stand_in, monkeypatch):
    monkeypatch.setenv(KEY_ENV, SECRET_KEY)
    stand_in.set("answer", "I would pick 3 and then 1.")
    view, points = _points()
    sel = _expert(stand_in.base_url).select(view, points, 2)
    assert sel.indices == [2, 0]
    assert sel.answered_by == "endpoint:stand-in-vlm" and sel.by_endpoint
    assert sel.answer == "I would pick 3 and then 1."
    (req,) = stand_in.requests
    assert req["path"] == "/v1/chat/completions"
    assert req["auth"] == f"Bearer {SECRET_KEY}"  # the key is sent, from the environment
    body = req["body"]
    assert body["model"] == "stand-in-vlm"
    text, image = body["messages"][0]["content"]
    assert text["text"].startswith(
        "Which of the contact points shown in the image can open the object? Please select 2 points."
    )
    url = image["image_url"]["url"]
    assert url.startswith("data:image/png;base64,")
    assert base64.b64decode(url.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"


def test_without_a_key_no_authorization_header(stand_in, monkeypatch):
    monkeypatch.delenv(KEY_ENV, raising=False)
    view, points = _points()
    assert _expert(stand_in.base_url).select(view, points, 1).by_endpoint
    assert stand_in.requests[0]["auth"] is None


def test_partial_answer_is_filled_by_the_offline_rule(stand_in):
    stand_in.set("answer", "4")
    view, points = _points()
    expert = _expert(stand_in.base_url)
    sel = expert.select(view, points, 3)
    assert sel.indices[0] == 3 and len(sel.indices) == 3 and len(set(sel.indices)) == 3
    assert sel.answered_by == "endpoint:stand-in-vlm (1 of 3; rest offline_rule)"
    rest = [i for i in expert.offline_ranking(view, points) if i != 3][:2]
    assert sel.indices[1:] == rest


def test_garbage_answer_falls_back_to_the_offline_rule(stand_in):
    stand_in.set("garbage")
    view, points = _points()
    expert = _expert(stand_in.base_url)
    sel = expert.select(view, points, 2)
    assert sel.answered_by == "offline_rule: unparsable answer" and not sel.by_endpoint
    assert sel.indices == expert.offline_ranking(view, points)[:2]
    assert "blurry" in sel.answer  # the caller sees what the endpoint said


def test_timeout_falls_back_to_the_offline_rule(stand_in):
    stand_in.set("slow")
    view, points = _points()
    start = time.perf_counter()
    sel = _expert(stand_in.base_url, timeout_s=0.3, retries=1).select(view, points, 2)
    assert time.perf_counter() - start < 1.9  # two tries of 0.3 s, not the server's 2 s
    assert sel.answered_by == "offline_rule: timeout after 0.3 s (2 tries)"
    assert len(stand_in.requests) == 2


def test_server_error_is_retried_then_falls_back(stand_in):
    stand_in.set("error")
    view, points = _points()
    sel = _expert(stand_in.base_url, retries=2).select(view, points, 1)
    assert sel.answered_by == "offline_rule: HTTP 500 (3 tries)"
    assert len(stand_in.requests) == 3


def test_server_down_falls_back_to_the_offline_rule(closed_port_url):
    view, points = _points()
    sel = _expert(closed_port_url, retries=1).select(view, points, 2)
    assert sel.answered_by == "offline_rule: connection failed (2 tries)"
    assert len(sel.indices) == 2


def test_no_endpoint_uses_the_offline_rule():
    view, points = _points()
    expert = _expert("")
    sel = expert.select(view, points, 2)
    assert sel.answered_by == "offline_rule: no endpoint configured"
    ranking = expert.offline_ranking(view, points)
    assert ranking == [0, 1, 2, 3] and sel.indices == [0, 1]  # by default: the position expert's order


def test_offline_rule_can_prefer_flat_patches():
    """With flat_weight > 0 and equal position scores, a crumpled patch loses to a flat face."""
    from lerobot_scvla.experts.position import ContactPoints
    from lerobot_scvla.experts.views import RGBDView

    near, _ = plane_view([0.0, 0.0, -1.0], 4.5, size=64)
    far, _ = plane_view([0.0, 0.0, -1.0], 5.0, size=64)
    depth = far.depth.copy()
    depth[:, 32:] = near.depth[:, 32:]
    # a crumpled patch around (48, 48): alternating depths
    depth[44:53, 44:53] += np.random.default_rng(0).normal(0, 0.05, (9, 9)).astype(np.float32)
    view = RGBDView.create(far.rgb, depth, far.intrinsics)
    pixels = np.array([[48, 48], [16, 16]])
    pts = ContactPoints(
        pixels, view.points[pixels[:, 1], pixels[:, 0]], np.array([0.8, 0.8]), np.zeros((64, 64))
    )
    assert _expert("", flat_weight=0.5).offline_ranking(view, pts) == [1, 0]
    assert _expert("").offline_ranking(view, pts) == [0, 1]  # flat_weight 0: the position order


def test_api_key_env_must_be_a_name_not_a_key():
    from lerobot_scvla.experts.chat import ChatEndpointConfig

    with pytest.raises(ValueError, match="not be the key itself"):
        ChatEndpointConfig(api_key_env=SECRET_KEY)
    assert ChatEndpointConfig(base_url="http://h/v1/chat/completions").url == "http://h/v1/chat/completions"
    assert ChatEndpointConfig(base_url="http://h/v1/").url == "http://h/v1/chat/completions"


def test_no_api_key_in_any_config_log_or_checkpoint(
    stand_in, position_checkpoint, tmp_path, monkeypatch, caplog
):
    """The key travels in the request header only: never in experts.json, a policy config, a checkpoint, a
    rollout log or the log output."""
    from lerobot_scvla.baselines.configuration_experts_pose import ExpertsPoseConfig
    from lerobot_scvla.experts.chat import ChatEndpointConfig
    from lerobot_scvla.experts.learned import LearnedExpert, LearnedExpertConfig
    from lerobot_scvla.experts.reasoning import ReasoningExpertConfig
    from lerobot_scvla.rollout_log import PolicyAttemptRecord, append_record
    from lerobot_scvla.schema import FailureCause

    monkeypatch.setenv(KEY_ENV, SECRET_KEY)
    stand_in.set("answer", "1, 3")
    caplog.set_level(logging.DEBUG)
    endpoint = ChatEndpointConfig(base_url=stand_in.base_url, model="stand-in-vlm", api_key_env=KEY_ENV)
    cfg = LearnedExpertConfig(top_k=4, reasoning=ReasoningExpertConfig(endpoint=endpoint))
    expert = LearnedExpert.from_path(position_checkpoint, config=cfg)
    view, _ = plane_view([0.1, 0.0, -1.0], region=(8, 16, 8, 16))
    feedback = expert.propose_for_view(FailureCause.BOTH, view, np.array([0, 0, 5.0, 0, 0, 1, 1, 0, 0]), 2)
    assert stand_in.requests[0]["auth"] == f"Bearer {SECRET_KEY}"  # the key was used
    stand_in.set("error")
    expert.zero_shot(view, 2)  # a failing request too: its error path must not leak the key either
    log = tmp_path / "rollout.jsonl"
    append_record(log, PolicyAttemptRecord(0, 1, "slow", expert_calls=feedback.calls))
    cfg.save(tmp_path / "bundle")
    expert.position.save_pretrained(tmp_path / "bundle")
    ExpertsPoseConfig(expert_path=str(position_checkpoint), reasoning=cfg.reasoning).save_pretrained(
        tmp_path / "policy"
    )
    written = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert {"experts.json", "config.json", "model.safetensors", "rollout.jsonl"} <= {p.name for p in written}
    for path in written:
        assert SECRET_KEY.encode() not in path.read_bytes(), path
    assert KEY_ENV in (tmp_path / "bundle" / "experts.json").read_text()  # only the variable's name
    assert SECRET_KEY not in caplog.text
    calls = json.loads(log.read_text())["expert_calls"]
    assert [c["expert"] for c in calls] == ["position", "reasoning", "rotation"]
    assert calls[1]["answered_by"] == "endpoint:stand-in-vlm"
