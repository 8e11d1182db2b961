"""``--env.assets=<folder>``: the env renders and scores a PartNet-Mobility object the test writes itself."""

from __future__ import annotations

import pytest

from lerobot_scvla import keys
from lerobot_scvla.scenes import shape_in_split

from .test_partnet import write_cabinet

pytestmark = pytest.mark.render


def test_env_and_oracle_on_a_partnet_folder(tmp_path, render_device):
    from lerobot_scvla.envs.sapien_env import SapienArticulatedEnv
    from lerobot_scvla.sim.oracle import oracle_pose

    write_cabinet(tmp_path / "7101", broken_meshes=True)
    split = "test" if shape_in_split("StorageFurniture", 7101, "test") else "train"
    with pytest.warns(UserWarning, match="skipped mesh"):
        env = SapienArticulatedEnv("StorageFurniture", split=split, assets=str(tmp_path), image_size=64)
        obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    front = obs[keys.PIXELS][keys.PIXELS_FRONT]
    assert front.std() > 3 and (obs[keys.RAW_DEPTH] > 0).mean() > 0.03
    assert env.task_description() in ("open the door", "open the drawer")
    wins = 0
    for i in range(4):
        env.reset(seed=i)
        _, reward, terminated, _, info = env.step(oracle_pose(env.scene_spec))
        wins += info["is_success"]
        assert terminated == info["is_success"]
    assert wins >= 3
    env.close()


def test_config_accepts_a_partnet_folder(tmp_path):
    from lerobot_scvla.envs.configuration_sapien import SapienArticulatedEnvConfig

    write_cabinet(tmp_path / "7102")
    cfg = SapienArticulatedEnvConfig(task="StorageFurniture", assets=str(tmp_path), split="train")
    envs = cfg.create_envs(n_envs=1)
    assert list(envs) == ["StorageFurniture"]
    for group in envs.values():
        for vec in group.values():
            vec.close()
