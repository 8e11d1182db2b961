"""The sapien_articulated env's episode contract, on real SAPIEN scenes (rendered on the CPU)."""

import numpy as np
import pytest

from lerobot_scvla import keys
from lerobot_scvla.pose import STOP_POSE
from lerobot_scvla.schema import FailureCause

pytestmark = pytest.mark.render

BAD_POSE = np.array([0.0, 0.0, 1.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0])  # pulls away from the object


@pytest.fixture(scope="module")
def make_env(render_device):
    from lerobot_scvla.envs.sapien_env import SapienArticulatedEnv

    def make(**kwargs):
        kwargs.setdefault("category", "Box")
        kwargs.setdefault("image_size", 64)
        kwargs.setdefault("max_attempts", 3)
        return SapienArticulatedEnv(**kwargs)

    return make


def oracle(env):
    from lerobot_scvla.sim.oracle import oracle_pose

    return oracle_pose(env.scene_spec)


def test_observation_matches_the_space_and_holds_no_labels(make_env):
    env = make_env()
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    assert not any(k.startswith("oracle") for k in obs)
    assert obs[keys.RAW_ATTEMPT_INDEX][0] == 0 and obs[keys.RAW_ATTEMPT_MAX][0] == 3
    assert not obs[keys.RAW_ATTEMPT_POSE].any()
    pixels = obs[keys.PIXELS]
    np.testing.assert_array_equal(pixels[keys.PIXELS_FRONT], pixels[keys.PIXELS_END_STATE])
    assert obs[keys.RAW_SCENE_INDEX][0] == 3 and info["is_success"] is False
    assert env.task_description().startswith("open the ")


def test_failure_restores_the_scene_and_success_terminates(make_env):
    env = make_env()
    obs0, _ = env.reset(seed=1)
    obs1, reward, term, trunc, info = env.step(BAD_POSE)
    assert not info["is_success"] and not term and not trunc and reward == 0.0
    assert info["failure_cause"] == int(FailureCause.BOTH)
    assert obs1[keys.RAW_ATTEMPT_INDEX][0] == 1
    np.testing.assert_allclose(obs1[keys.RAW_ATTEMPT_POSE], BAD_POSE, atol=1e-6)
    np.testing.assert_array_equal(obs1[keys.PIXELS][keys.PIXELS_FRONT], obs0[keys.PIXELS][keys.PIXELS_FRONT])
    obs2, reward, term, trunc, info = env.step(oracle(env))
    assert info["is_success"] and term and not trunc and reward == 1.0
    assert info["displacement"] > 0.1
    end = obs2[keys.PIXELS][keys.PIXELS_END_STATE].astype(int)
    assert np.abs(end - obs2[keys.PIXELS][keys.PIXELS_FRONT].astype(int)).mean() > 0.5  # the part moved


def test_attempt_budget_truncates_and_stop_ends_as_it_stands(make_env):
    env = make_env(max_attempts=2)
    env.reset(seed=0)
    assert env.step(BAD_POSE)[3] is False
    _, _, term, trunc, info = env.step(BAD_POSE)
    assert trunc and not term and not info["is_success"]
    env.reset(seed=0)
    _, _, term, trunc, info = env.step(STOP_POSE)
    assert term and not trunc and info["stopped"] and not info["is_success"]


def test_oracle_labels_only_under_the_flag(make_env):
    env = make_env(oracle_labels=True)
    env.reset(seed=2)
    obs, *_ = env.step(BAD_POSE)
    assert obs[keys.RAW_ORACLE_SUCCESS][0] == 0.0 and obs[keys.RAW_ORACLE_CAUSE][0] == int(FailureCause.BOTH)


def test_sub_envs_sharing_one_world_keep_their_own_scenes(make_env):
    """Interleaved steps of two envs give the results each gets alone."""
    a, b = make_env(category="Box"), make_env(category="Laptop")
    a.reset(seed=4)
    b.reset(seed=5)
    pa, pb = oracle(a), oracle(b)
    ra = a.step(pa)[4]
    rb = b.step(pb)[4]
    alone_a = make_env(category="Box")
    alone_a.reset(seed=4)
    assert alone_a.step(pa)[4]["displacement"] == pytest.approx(ra["displacement"], abs=1e-6)
    assert ra["is_success"] and rb["is_success"]


def test_rollout_log_has_one_record_per_attempt(make_env, tmp_path):
    from lerobot_scvla.rollout_log import read_records

    log = tmp_path / "env.jsonl"
    env = make_env(rollout_log=str(log))
    env.reset(seed=6)
    env.step(BAD_POSE)
    env.step(oracle(env))
    recs = list(read_records(log))
    assert [(r.scene_index, r.attempt, r.success, r.cause) for r in recs] == [
        (6, 0, False, "both"),
        (6, 1, True, "none"),
    ]


def test_wrong_action_is_a_clear_error(make_env):
    env = make_env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="9-float"):
        env.step(np.zeros(7))


def test_groups_keep_built_categories_and_named_unknown_ones_fail(tmp_path):
    from lerobot_scvla.categories import SEEN_CATEGORIES, UNSEEN_CATEGORIES
    from lerobot_scvla.envs.configuration_sapien import SapienArticulatedEnvConfig
    from lerobot_scvla.envs.factory import available_categories
    from tests.sim.test_partnet import write_cabinet

    assert available_categories(SapienArticulatedEnvConfig(task="seen")) == list(SEEN_CATEGORIES)
    assert available_categories(SapienArticulatedEnvConfig(task="unseen")) == list(UNSEEN_CATEGORIES)
    # With a PartNet-Mobility folder, only the categories it has objects of.
    write_cabinet(tmp_path / "7001")
    assets = str(tmp_path)
    seen = available_categories(SapienArticulatedEnvConfig(task="seen", assets=assets))
    assert seen == ["StorageFurniture"]
    with pytest.raises(ValueError, match="No PartNet-Mobility objects"):
        available_categories(SapienArticulatedEnvConfig(task="Toilet", assets=assets))
    with pytest.raises(ValueError, match="none of"):
        available_categories(SapienArticulatedEnvConfig(task="unseen", assets=assets))
