"""The grasp expert on the rendered keyframe env: depth reaches the policy as lerobot-eval gives it, and a
grasp 5 cm off the USB stick becomes one that takes it out (the same keyframes without the expert do not)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lerobot_scvla import keys
from lerobot_scvla.sim.keyframe_tasks.codec import encode_keyframe

pytestmark = [pytest.mark.slow, pytest.mark.render]

SIZE = 96
SEED = 0  # a test scene whose stick the front camera sees


def _episode(
    max_corrections: int, render_device, slow_system: str = "fast_then_experts", expert: str = "grasp"
) -> tuple[bool, list]:
    """One take_usb_out episode: the demonstrator's keyframes as the fast ones, 5 cm off from the grasp on.

    With ``slow_system="model"`` the self-correcting slow system runs with scripted judgements: detection
    rejects the first grasp (and nothing else), the cause is the gripper, and the corrected keyframe is the
    grasp the fast system meant (so what moves it onto the stick is the expert).
    """
    from lerobot.configs.types import FeatureType, PolicyFeature
    from lerobot.envs.utils import preprocess_observation

    from lerobot_scvla.envs.keyframes_env import SapienKeyframesEnv
    from lerobot_scvla.envs.processor import SapienObservationStep
    from lerobot_scvla.policy.modeling_scvla import SCVLAPolicy
    from lerobot_scvla.policy.processor_steps import POSE_OFFSET, POSE_SCALE
    from lerobot_scvla.sim.keyframe_tasks.keyframe_world import demonstrator_keyframes
    from tests.policy.conftest import small_config

    env = SapienKeyframesEnv("take_usb_out", image_size=SIZE)
    raw, _ = env.reset(seed=SEED)
    ext = env.world().extrinsics
    plan = [encode_keyframe(k, "camera", ext).astype(np.float64) for k in demonstrator_keyframes(
        "take_usb_out", env.task_seed)]  # fmt: skip
    grasp = next(
        i for i, k in enumerate(demonstrator_keyframes("take_usb_out", env.task_seed)) if k.label == "grasp"
    )
    shift = np.asarray(ext, np.float64).reshape(3, 4)[:, :3] @ np.array(
        [0.0, 0.05, 0.0]
    )  # 5 cm along world y
    meant = [p.copy() for p in plan]
    for p in meant[grasp:]:  # the fast system thinks the stick is 5 cm to the side, from its grasp on
        p[:3] += shift
    cfg = small_config(gripper_action=True, ablations={"slow_system": slow_system},
                       slow={"max_corrections": max_corrections})  # fmt: skip
    cfg.experts.name = expert
    cfg.input_features = {cfg.front_key: PolicyFeature(type=FeatureType.VISUAL, shape=(3, SIZE, SIZE))}
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(10,))}
    policy = SCVLAPolicy(cfg)
    sent = []

    def fast(batch, i, trace, spent=0):  # the plan's next keyframe, the gripper as +1 open / -1 closed
        step = int(batch[keys.OBS_KEYFRAME_INDEX][i]) - spent
        pose = meant[min(step, len(meant) - 1)]
        return np.append(pose[:9], 1.0 if pose[9] > 0.5 else -1.0)

    policy.fast_pose = fast
    if slow_system == "model":
        from lerobot_scvla.schema import FailureCause

        checker, memory = policy.slow_system, lambda: policy.keyframe_memory[0]
        checker.detect = lambda obs, pose: not (memory().grasp_sent and memory().corrections == 0)
        checker.cause = lambda obs, pose: FailureCause.GRIPPER
        checker.correct_keyframe = lambda obs, failed, cause: np.append(
            obs.normalizer.normalize(failed), -1.0
        )
    policy.reset()
    step = SapienObservationStep()
    for _ in range(env.max_keyframes):
        batched = {k: (v[None] if isinstance(v, np.ndarray) else {kk: vv[None] for kk, vv in v.items()})
                   for k, v in raw.items()}  # fmt: skip
        obs = step.observation(preprocess_observation(batched))
        assert obs[keys.DEPTH].shape == (1, 1, SIZE, SIZE) and float(obs[keys.DEPTH].max()) > 0
        obs.update({"task": [env.task], POSE_OFFSET: torch.zeros(1, 9), POSE_SCALE: torch.ones(1, 9)})
        action = policy.select_action(obs)[0].numpy().astype(np.float64)
        sent.append(action)
        action[9] = 1.0 if action[9] > 0 else 0.0  # the post-processor's unnormalized gripper
        raw, _, terminated, truncated, info = env.step(action.astype(np.float32))
        if terminated or truncated:
            return bool(info["is_success"]), sent
    return False, sent


def test_the_grasp_expert_turns_a_grasp_5_cm_off_into_a_success(render_device):
    with_expert, sent = _episode(max_corrections=3, render_device=render_device)
    without, _ = _episode(max_corrections=0, render_device=render_device)
    assert with_expert and not without
    assert len(sent) >= 5  # approach, pre-grasp, the expert's pre-grasp, its grasp, its pull


def test_the_slow_systems_correction_of_a_rejected_grasp_5_cm_off_is_placed_by_the_expert(render_device):
    corrected, sent = _episode(max_corrections=3, render_device=render_device, slow_system="model")
    alone, _ = _episode(max_corrections=3, render_device=render_device, slow_system="model", expert="depth")
    assert corrected and not alone  # the same correction without the grasp expert misses again
    closes = [i for i in range(1, len(sent)) if sent[i][9] < 0.5 < sent[i - 1][9]]  # 1 open, 0 closed
    assert len(closes) == 2  # the rejected grasp, then the expert's after its pre-grasp (open)
