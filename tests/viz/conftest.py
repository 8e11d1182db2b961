"""Fixtures of the viewer tests: a real rollout log, a tiny SC-VLA dataset, a plain LeRobot dataset.

Everything rendered uses one image size (32 px), so the whole session shares one SAPIEN Scene.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from lerobot_scvla import keys, schema
from lerobot_scvla.categories import ALL_CATEGORIES
from lerobot_scvla.rollout_log import ExpertCall, PolicyAttemptRecord, append_record

SIZE = 32
CATEGORY = "StorageFurniture"
FAST_PROMPT = "Predict the contact point and orientation for open the drawer."
FAST_ANSWER = (
    "The contact point is [12, -3, 40], the gripper up 3D direction is [1, 2, 45], and the gripper forward "
    "3D direction is [40, -10, 2]."
)
DETECT_PROMPT = "Is the drawer open? Please answer yes or no."


def off_part(good: np.ndarray) -> np.ndarray:
    """The oracle pose moved sideways off the part (a position error)."""
    bad = np.asarray(good, dtype=np.float64).copy()
    bad[0] += 0.45
    bad[1] += 0.3
    return bad


@dataclass
class RolloutLogs:
    env_log: Path
    policy_log: Path
    scene_index: int
    bad: np.ndarray
    good: np.ndarray
    candidates: np.ndarray
    scores: list[float]
    displacements: list[float]
    intrinsics: np.ndarray
    extrinsics: np.ndarray
    front: np.ndarray
    end_states: list[np.ndarray]


@pytest.fixture(scope="session")
def rollout_logs(tmp_path_factory, render_device) -> RolloutLogs:
    """A scene run in ``SapienArticulatedEnv``: a pose off the part, then the oracle; plus a policy log."""
    from lerobot_scvla.envs.sapien_env import SapienArticulatedEnv
    from lerobot_scvla.sim.oracle import oracle_pose

    folder = tmp_path_factory.mktemp("rollout")
    env_log, policy_log = folder / "env.jsonl", folder / "policy.jsonl"
    env = SapienArticulatedEnv(CATEGORY, image_size=SIZE, max_attempts=3, rollout_log=str(env_log))
    obs, _ = env.reset(seed=0)
    good = oracle_pose(env.scene_spec)
    bad = off_part(good)
    steps = [env.step(bad), env.step(good)]
    infos = [s[4] for s in steps]
    assert not infos[0]["is_success"] and infos[1]["is_success"], infos
    candidates = np.stack([good, good + np.r_[0.04, 0.02, 0.0, 0, 0, 0, 0, 0, 0]])
    scores = [0.9, 0.55]
    append_record(
        policy_log,
        PolicyAttemptRecord(0, 0, "fast", {"fast": FAST_PROMPT}, {"fast": FAST_ANSWER}, [], 0.2, list(bad)),
    )
    append_record(
        policy_log,
        PolicyAttemptRecord(
            0,
            1,
            "slow",
            {"detect": DETECT_PROMPT, "cause": "Why did it fail?", "correct": "Correct the failed pose."},
            {"detect": "no", "cause": "position", "correct": FAST_ANSWER},
            [ExpertCall("position", candidates.tolist(), scores, "where2act", 0.05)],
            0.8,
            list(good),
        ),
    )
    return RolloutLogs(
        env_log,
        policy_log,
        0,
        bad,
        good,
        candidates,
        scores,
        [float(i["displacement"]) for i in infos],
        np.asarray(obs["camera.intrinsics"], dtype=np.float64).reshape(3, 3),
        np.asarray(obs["camera.extrinsics"], dtype=np.float64).reshape(3, 4),
        obs["pixels"]["front"].copy(),
        [s[0]["pixels"]["end_state"].copy() for s in steps],
    )


@dataclass
class ScvlaDataset:
    repo_id: str
    root: Path
    frames: list[dict]


def _pad(poses: np.ndarray, k: int = schema.MAX_CANDIDATES) -> tuple[np.ndarray, np.ndarray]:
    out = np.zeros((k, 9), dtype=np.float32)
    mask = np.zeros(k, dtype=np.int64)
    out[: len(poses)] = poses
    mask[: len(poses)] = 1
    return out.reshape(-1), mask  # the schema stores candidates flat


@pytest.fixture(scope="session")
def scvla_dataset(tmp_path_factory, render_device) -> ScvlaDataset:
    """Two 1-frame episodes of a rendered scene: a failure (with correction and candidates), a success."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_scvla.scenes import SceneKey
    from lerobot_scvla.sim.labels import failure_cause
    from lerobot_scvla.sim.oracle import oracle_pose, oracle_poses
    from lerobot_scvla.sim.world import get_world

    world = get_world(render=True, image_size=SIZE)
    spec = world.load(SceneKey(CATEGORY, "train", 0, 1))
    obs = world.render()
    good = oracle_pose(spec)
    bad = off_part(good)
    res_bad = world.execute(bad, render_end_state=True)
    res_good = world.execute(good, render_end_state=True)
    world.restore()
    assert not res_bad.success and res_good.success
    cands = oracle_poses(spec, spec.key.action_rng("viz-test"), 3)
    cand_arr, cand_mask = _pad(cands)
    none_arr, none_mask = _pad(np.zeros((0, 9)))
    common = {
        keys.FRONT: obs.rgb,
        keys.DEPTH: obs.depth,
        keys.INTRINSICS: obs.intrinsics.reshape(-1),
        keys.EXTRINSICS: obs.extrinsics.reshape(-1),
        keys.ACTION: good.astype(np.float32),
        keys.SCENE_INDEX: np.array([1]),
        keys.SCENE_CATEGORY: np.array([list(ALL_CATEGORIES).index(CATEGORY)]),
        keys.SCENE_SPLIT: np.array([0]),
        keys.SCENE_SEED: np.array([0]),
        "task": spec.task,
    }
    failure = {
        **common,
        keys.END_STATE: res_bad.end_state.rgb,
        keys.ATTEMPT_POSE: bad.astype(np.float32),
        keys.ATTEMPT_SUCCESS: np.array([0]),
        keys.ATTEMPT_CAUSE: np.array([int(failure_cause(spec, bad, False))]),
        keys.CANDIDATES: cand_arr,
        keys.CANDIDATE_SCORES: np.array([0.9, 0.7, 0.4, 0, 0, 0, 0, 0], dtype=np.float32),
        keys.CANDIDATE_MASK: cand_mask,
        keys.CANDIDATE_SOURCE: np.array([int(schema.CandidateSource.PRIVILEGED_NOISE)]),
        keys.FAILURE_ID: np.array([0]),
        keys.CANDIDATE_INDEX: np.array([0]),
        keys.DISPLACEMENT: np.array([res_bad.displacement], dtype=np.float32),
    }
    success = {
        **common,
        keys.END_STATE: res_good.end_state.rgb,
        keys.ATTEMPT_POSE: good.astype(np.float32),
        keys.ATTEMPT_SUCCESS: np.array([1]),
        keys.ATTEMPT_CAUSE: np.array([0]),
        keys.CANDIDATES: none_arr,
        keys.CANDIDATE_SCORES: np.zeros(schema.MAX_CANDIDATES, dtype=np.float32),
        keys.CANDIDATE_MASK: none_mask,
        keys.CANDIDATE_SOURCE: np.array([0]),
        keys.FAILURE_ID: np.array([-1]),
        keys.CANDIDATE_INDEX: np.array([-1]),
        keys.DISPLACEMENT: np.array([res_good.displacement], dtype=np.float32),
    }
    root = tmp_path_factory.mktemp("scvla_ds") / "ds"
    repo_id = "local/scvla_viz"
    ds = LeRobotDataset.create(
        repo_id=repo_id, fps=1, root=root, features=schema.dataset_features(SIZE), use_videos=False
    )
    for fr in (failure, success):
        ds.add_frame(dict(fr))
        ds.save_episode()
    ds.finalize()
    return ScvlaDataset(repo_id, root, [failure, success])


@dataclass
class PlainDataset:
    repo_id: str
    root: Path
    states: np.ndarray
    images: np.ndarray
    task: str


@pytest.fixture(scope="session")
def plain_dataset(tmp_path_factory) -> PlainDataset:
    """A LeRobot dataset that is not SC-VLA's: one camera, a state, an action; 3 frames of one episode."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    features = {
        "observation.images.cam": {
            "dtype": "image",
            "shape": (16, 16, 3),
            "names": ["height", "width", "channels"],
        },
        "observation.state": {"dtype": "float32", "shape": (3,), "names": ["x", "y", "theta"]},
        "action": {"dtype": "float32", "shape": (2,), "names": None},
    }
    rng = np.random.default_rng(0)
    states = rng.normal(size=(3, 3)).astype(np.float32)
    images = rng.integers(0, 255, size=(3, 16, 16, 3), dtype=np.uint8)
    root = tmp_path_factory.mktemp("plain_ds") / "ds"
    repo_id, task = "local/plain_viz", "push the block"
    ds = LeRobotDataset.create(repo_id=repo_id, fps=10, root=root, features=features, use_videos=False)
    for i in range(3):
        ds.add_frame(
            {
                "observation.images.cam": images[i],
                "observation.state": states[i],
                "action": np.array([i, -i], dtype=np.float32),
                "task": task,
            }
        )
    ds.save_episode()
    ds.finalize()
    return PlainDataset(repo_id, root, states, images, task)
