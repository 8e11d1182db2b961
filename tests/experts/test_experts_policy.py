"""``--policy.type=scvla_experts``: the experts' zero-shot pose, in a batch and through lerobot-eval."""

import json
import subprocess

import numpy as np
import pytest
import torch

from tests.conftest import venv_command
from tests.experts.conftest import plane_view


def _batch(views, attempt: int, scenes):
    from lerobot_scvla import keys

    return {
        keys.FRONT: torch.stack([torch.from_numpy(v.rgb).permute(2, 0, 1).float() / 255.0 for v in views]),
        keys.DEPTH: torch.stack([torch.from_numpy(v.depth)[None] for v in views]),
        keys.INTRINSICS: torch.stack([torch.from_numpy(v.intrinsics).float().reshape(-1) for v in views]),
        keys.EXTRINSICS: torch.stack([torch.from_numpy(v.extrinsics).float() for v in views]),
        keys.OBS_ATTEMPT_INDEX: torch.full((len(views), 1), float(attempt)),
        keys.OBS_ATTEMPT_MAX: torch.full((len(views), 1), 4.0),
        keys.OBS_SCENE_INDEX: torch.tensor([[float(s)] for s in scenes]),
        "task": [v.task for v in views],
    }


def test_one_candidate_per_attempt_then_stop(position_checkpoint, tmp_path):
    from lerobot.policies.factory import get_policy_class, make_pre_post_processors

    from lerobot_scvla.baselines.configuration_experts_pose import ExpertsPoseConfig
    from lerobot_scvla.rollout_log import read_records

    log = tmp_path / "policy.jsonl"
    cfg = ExpertsPoseConfig(expert_path=str(position_checkpoint), top_k=2, device="cpu", rollout_log=str(log))
    policy = get_policy_class("scvla_experts")(cfg)
    pre, post = make_pre_post_processors(cfg)
    views = [plane_view([0.2, 0.0, -1.0], region=(6, 14, 6, 14))[0], plane_view([0.0, 0.3, -1.0])[0]]
    policy.reset()
    first = post(policy.select_action(pre(_batch(views, 0, [3, 4]))))
    assert first.shape == (2, 9) and torch.all(first[:, 3:6].norm(dim=1) > 0.99)
    second = policy.select_action(_batch(views, 1, [3, 4]))
    third = policy.select_action(_batch(views, 2, [3, 4]))
    assert not torch.allclose(first, second)
    assert torch.all(third == 0)  # candidates exhausted: the stop pose
    records = list(read_records(log))
    assert [(r.scene_index, r.attempt, r.system) for r in records] == [
        (3, 0, "other"), (4, 0, "other"), (3, 1, "other"), (4, 1, "other"), (3, 2, "stop"), (4, 2, "stop"),
    ]  # fmt: skip
    assert [c.expert for c in records[0].expert_calls] == ["position", "reasoning", "rotation"]
    assert records[0].prompts["reasoning"].startswith("Which of the contact points")
    assert records[2].expert_calls == []  # later attempts reuse the episode's candidates
    with pytest.raises(NotImplementedError, match="scvla-train-position-expert"):
        policy.forward({})


def test_missing_inputs_are_named(position_checkpoint):
    from lerobot_scvla import keys
    from lerobot_scvla.baselines.configuration_experts_pose import ExpertsPoseConfig
    from lerobot_scvla.baselines.modeling_experts_pose import ExpertsPosePolicy

    policy = ExpertsPosePolicy(ExpertsPoseConfig(expert_path=str(position_checkpoint), device="cpu"))
    batch = _batch([plane_view([0.0, 0.0, -1.0])[0]], 0, [0])
    del batch[keys.DEPTH]
    with pytest.raises(KeyError, match="observation.images.depth"):
        policy.select_action(batch)


@pytest.mark.slow
@pytest.mark.render
def test_lerobot_eval_runs_the_experts(position_checkpoint, stand_in, tmp_path, render_device):
    """Two Box episodes through lerobot-eval, the reasoning expert answered by the stand-in endpoint."""
    from lerobot_scvla.rollout_log import EnvAttemptRecord, PolicyAttemptRecord, join_records, read_records

    stand_in.set("answer", "1, 3")  # two of the three drawn points, one per attempt
    out_dir, env_log, pol_log = tmp_path / "eval", tmp_path / "env.jsonl", tmp_path / "policy.jsonl"
    cmd = [
        venv_command("lerobot-eval"),
        "--policy.type=scvla_experts",
        f"--policy.expert_path={position_checkpoint}",
        "--policy.top_k=3",
        f"--policy.reasoning.endpoint.base_url={stand_in.base_url}",
        "--policy.reasoning.endpoint.model=stand-in-vlm",
        f"--policy.rollout_log={pol_log}",
        "--policy.device=cpu",
        "--env.type=sapien_articulated",
        "--env.task=Box",
        "--env.split=test",
        "--env.max_attempts=2",
        "--env.image_size=64",
        f"--env.rollout_log={env_log}",
        "--eval.n_episodes=2",
        "--eval.batch_size=1",
        "--eval.use_async_envs=false",
        "--seed=0",
        f"--output_dir={out_dir}",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    info = json.loads((out_dir / "eval_info.json").read_text())
    assert len(info["per_task"][0]["metrics"]["successes"]) == 2
    joined = join_records(list(read_records(env_log)) + list(read_records(pol_log)))
    assert joined and all(isinstance(j.env, EnvAttemptRecord) for j in joined)
    assert all(isinstance(j.policy, PolicyAttemptRecord) for j in joined)
    firsts = [j.policy for j in joined if j.attempt == 0]
    assert len(firsts) == 2
    for rec in firsts:
        by = {c.expert: c.answered_by for c in rec.expert_calls}
        assert by == {"position": "position_net", "reasoning": "endpoint:stand-in-vlm", "rotation": "pca_box"}
    assert stand_in.requests and all(r["path"] == "/v1/chat/completions" for r in stand_in.requests)
    np.testing.assert_allclose(np.linalg.norm(np.asarray(joined[0].env.pose[3:6])), 1.0, atol=1e-5)
