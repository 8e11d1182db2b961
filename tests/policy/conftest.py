"""Fixtures of the policy tests: a tiny synthetic SC-VLA dataset (real schema) and a small policy on it."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

REPO_ID = "local/scvla_policy_tests"
IMAGE_SIZE = 64


@pytest.fixture(scope="session")
def synthetic_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A LeRobotDataset with ``schema.dataset_features(64)``: successes and failures of every cause."""
    from lerobot_scvla.testing import build_synthetic_dataset

    root = tmp_path_factory.mktemp("scvla_data") / "ds"
    build_synthetic_dataset(root, REPO_ID, image_size=IMAGE_SIZE, num_success=12, num_failure=8, seed=0)
    return root


@pytest.fixture(scope="session")
def dataset(synthetic_root: Path):
    from lerobot.datasets import LeRobotDataset

    return LeRobotDataset(REPO_ID, root=synthetic_root, depth_output_unit="m")


SMALL_TINY = dict(
    image_grid=2, lm_hidden_size=64, lm_layers=2, lm_heads=2, lm_kv_heads=2, lm_intermediate_size=128
)


def small_config(**overrides):
    """A small SC-VLA config: fields as keywords, blocks as dicts (``slow={"max_corrections": 1}``)."""
    from lerobot_scvla.policy.configuration_scvla import SCVLAConfig, config_blocks

    block_types = config_blocks()
    blocks: dict[str, dict] = {"tiny": dict(SMALL_TINY), "adapters": {"rank": 4}}
    top = dict(device="cpu", push_to_hub=False, image_size=IMAGE_SIZE)
    for key, value in overrides.items():
        if key in block_types:
            blocks.setdefault(key, {}).update(value)
        else:
            top[key] = value
    return SCVLAConfig(**top, **{k: block_types[k](**v) for k, v in blocks.items()})


def make_small_policy(dataset, **overrides):
    """A fresh policy and its processors, built the way lerobot-train builds them."""
    from lerobot.policies.factory import make_policy, make_pre_post_processors

    torch.manual_seed(0)
    cfg = small_config(**overrides)
    policy = make_policy(cfg, ds_meta=dataset.meta)
    pre, post = make_pre_post_processors(cfg, dataset_stats=dataset.meta.stats)
    return policy, pre, post


@pytest.fixture(scope="module")
def small_policy(dataset):
    return make_small_policy(dataset)


def raw_batch(dataset, indices) -> dict:
    """Frames collated like LeRobot's DataLoader does."""
    return torch.utils.data.default_collate([dataset[i] for i in indices])


def frame_indices(dataset) -> dict[str, list[int]]:
    """Indices of success frames and of failure frames by cause word."""
    from lerobot_scvla.schema import FailureCause

    out: dict[str, list[int]] = {"success": []}
    for i in range(len(dataset)):
        item = dataset[i]
        if int(item["observation.attempt.success"]) == 1:
            out["success"].append(i)
        else:
            out.setdefault(FailureCause(int(item["observation.attempt.cause"])).word, []).append(i)
    return out


def env_observation(dataset, indices, attempt: int) -> dict:
    """An env-like observation (what lerobot-eval hands the pre-processor): no labels, no action."""
    from lerobot_scvla import keys

    batch = raw_batch(dataset, indices)
    obs = {
        k: batch[k]
        for k in (
            keys.FRONT,
            keys.END_STATE,
            keys.DEPTH,
            keys.INTRINSICS,
            keys.EXTRINSICS,
            keys.ATTEMPT_POSE,
        )
    }
    n = len(indices)
    if attempt == 0:
        obs[keys.ATTEMPT_POSE] = torch.zeros(n, 9)
    obs[keys.OBS_ATTEMPT_INDEX] = torch.full((n, 1), float(attempt))
    obs[keys.OBS_ATTEMPT_MAX] = torch.full((n, 1), 4.0)
    obs[keys.OBS_SCENE_INDEX] = torch.arange(n, dtype=torch.float32)[:, None]
    obs["task"] = list(batch["task"])
    return obs
