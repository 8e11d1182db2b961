"""The sapien_keyframes env's config, its 7-DoF action codec, and its episodes on a physics-only world.

No render device needed: the env runs on a physics-only :class:`KeyframeWorld` (black images). The
lerobot-eval run with rendering is ``tests/envs/test_keyframes_eval.py``.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from lerobot_scvla import keys
from lerobot_scvla.baselines.configuration_demonstrator import KeyframeDemonstratorConfig
from lerobot_scvla.baselines.modeling_demonstrator import STOP_ACTION, KeyframeDemonstratorPolicy
from lerobot_scvla.envs.configuration_keyframes import (
    DEMONSTRATOR_KEYFRAMES,
    KEYFRAME_MARGIN,
    SPLIT_SEED_BASE,
    SapienKeyframesEnvConfig,
)
from lerobot_scvla.envs.keyframes_env import SapienKeyframesEnv, create_keyframe_envs
from lerobot_scvla.pose import world_to_camera
from lerobot_scvla.sim.keyframe_tasks.codec import (
    KEYFRAME_ACTION_DIM,
    decode_action,
    encode_keyframe,
    encode_pose,
    is_stop_action,
)
from lerobot_scvla.sim.keyframe_tasks.demonstrator import Keyframe7, home_pose
from lerobot_scvla.sim.keyframe_tasks.keyframe_world import KeyframeWorld, demonstrator_keyframes
from lerobot_scvla.sim.keyframe_tasks.physics import pose_matrix
from lerobot_scvla.sim.keyframe_tasks.tasks import TASK_NAMES
from lerobot_scvla.sim.keyframe_tasks.visuals import (
    CAMERA_EYE,
    CAMERA_TARGET,
    FLOOR_COLOUR,
    camera_view,
    front_camera_matrices,
)


@pytest.fixture(scope="module")
def world():
    """One physics-only keyframe world for the module."""
    return KeyframeWorld(render=False)


def _batch(obs: dict) -> dict[str, torch.Tensor]:
    """The keys lerobot-eval gives the demonstrator, from one raw observation."""
    raw = {
        keys.OBS_KEYFRAME_TASK: keys.RAW_KEYFRAME_TASK,
        keys.OBS_KEYFRAME_SEED: keys.RAW_KEYFRAME_SEED,
        keys.OBS_KEYFRAME_INDEX: keys.RAW_KEYFRAME_INDEX,
    }
    batch = {k: torch.from_numpy(obs[v])[None] for k, v in raw.items()}
    batch[keys.EXTRINSICS] = torch.from_numpy(obs[keys.RAW_EXTRINSICS])[None]
    return batch


# ------------------------------------------------------------------------------------------------ config
def test_config_defaults_features_and_budgets():
    cfg = SapienKeyframesEnvConfig()
    assert cfg.type == "sapien_keyframes"
    assert cfg.tasks == list(TASK_NAMES)
    assert cfg.features[keys.ACTION].shape == (KEYFRAME_ACTION_DIM,) == (10,)
    assert set(cfg.features) <= set(cfg.features_map)
    assert cfg.features_map[keys.RAW_STATE_PLACEHOLDER] == "observation.state"
    assert {cfg.budget(t) for t in TASK_NAMES} == {
        DEMONSTRATOR_KEYFRAMES[t] + KEYFRAME_MARGIN for t in TASK_NAMES
    }
    one = SapienKeyframesEnvConfig(task="close_box", max_keyframes=4, pose_frame="world", split="train")
    assert one.tasks == ["close_box"] and one.budget("close_box") == 4
    assert one.gym_kwargs == {
        "split": "train", "image_size": 128, "pose_frame": "world", "speed": 0.1, "depth": True
    }  # fmt: skip
    assert not SapienKeyframesEnvConfig(depth=False).gym_kwargs["depth"]


def test_depth_is_observed_but_no_camera_lerobot_checks_against_a_keyframe_checkpoint():
    from lerobot.configs.types import FeatureType, PolicyFeature
    from lerobot.policies.utils import validate_visual_features_consistency

    from lerobot_scvla.policy.configuration_scvla import SCVLAConfig

    env = SapienKeyframesEnvConfig()
    assert keys.RAW_DEPTH not in env.features and env.gym_kwargs["depth"]
    for cameras in ([keys.FRONT], [keys.FRONT, keys.END_STATE]):  # trained on demonstrations / on faults
        policy = SCVLAConfig()
        image = PolicyFeature(type=FeatureType.VISUAL, shape=(3, 96, 96))
        policy.input_features = dict.fromkeys(cameras, image)
        renamed = {env.features_map[k]: f for k, f in env.features.items()}
        validate_visual_features_consistency(policy, renamed)  # lerobot-eval's check: no error


def test_configs_registered_and_parse_like_the_cli():
    import draccus
    from lerobot.configs import PreTrainedConfig
    from lerobot.envs.configs import EnvConfig

    assert EnvConfig.get_choice_class("sapien_keyframes") is SapienKeyframesEnvConfig
    assert PreTrainedConfig.get_choice_class("scvla_demonstrator") is KeyframeDemonstratorConfig
    args = ["--task=unplug_charger", "--split=train", "--max_keyframes=6", "--pose_frame=world"]
    cfg = draccus.parse(SapienKeyframesEnvConfig, args=args)
    assert (cfg.task, cfg.split, cfg.budget("unplug_charger"), cfg.pose_frame) == (
        "unplug_charger",
        "train",
        6,
        "world",
    )
    with pytest.raises(ValueError):
        KeyframeDemonstratorConfig(pose_frame="base")


@pytest.mark.parametrize(
    "kwargs",
    [
        {"task": "open_box"},
        {"split": "test_b"},
        {"pose_frame": "base"},
        {"max_keyframes": -1},
        {"image_size": 16},
        {"max_parallel_tasks": 2},
    ],
)
def test_config_rejects_bad_flags(kwargs):
    with pytest.raises(ValueError):
        SapienKeyframesEnvConfig(**kwargs)


def test_budget_table_counts_the_demonstrators_keyframes():
    for name in TASK_NAMES:
        assert len(demonstrator_keyframes(name, 0)) == DEMONSTRATOR_KEYFRAMES[name], name


def test_create_envs_one_group_per_task_lazily():
    envs = create_keyframe_envs(SapienKeyframesEnvConfig(), n_envs=2)
    assert list(envs) == list(TASK_NAMES)
    vec = envs["close_fridge"][0]
    assert vec.num_envs == 2
    assert vec.call("_max_episode_steps") == (10, 10)
    assert vec.call("task_description")[0] == "close the fridge"
    vec.close()


# ------------------------------------------------------------------------------------------------- codec
def test_codec_uses_the_library_layout_and_round_trips():
    rng = np.random.default_rng(0)
    _, ext = front_camera_matrices(128)
    for k in range(20):
        rot = Rotation.random(random_state=k).as_matrix()
        pos = rng.uniform(-0.5, 0.5, 3)
        frame = Keyframe7(pos, rot, bool(k % 2), "x")
        world = encode_keyframe(frame, "world")
        np.testing.assert_allclose(world, [*pos, *rot[:, 2], *rot[:, 0], float(k % 2)], atol=1e-6)
        cam = encode_keyframe(frame, "camera", ext)
        np.testing.assert_allclose(cam[:9], world_to_camera(world[:9], ext), atol=1e-5)
        for name, action in (("world", world), ("camera", cam)):
            back = decode_action(action, name, ext)
            np.testing.assert_allclose(back.position, pos, atol=1e-5)
            np.testing.assert_allclose(back.rotation, rot, atol=1e-5)
            assert back.gripper_open is bool(k % 2)


def test_codec_gripper_threshold_stop_and_errors():
    pose = encode_pose([0.1, 0.0, 0.3], np.eye(3), 0.0, "world")
    assert decode_action([*pose[:9], 0.51], "world").gripper_open
    assert not decode_action([*pose[:9], 0.49], "world").gripper_open
    assert is_stop_action(STOP_ACTION) and not is_stop_action(pose)
    with pytest.raises(ValueError, match="stop"):
        decode_action(STOP_ACTION, "world")
    with pytest.raises(ValueError, match="10 finite"):
        decode_action(pose[:9], "world")
    with pytest.raises(ValueError, match="extrinsics"):
        decode_action(pose, "camera", None)


@pytest.mark.parametrize("task", [None, *TASK_NAMES])
def test_front_camera_looks_at_its_target(task):
    k, ext = front_camera_matrices(64, task)
    eye_w, target_w = camera_view(task)
    eye = ext[:, :3] @ np.asarray(eye_w) + ext[:, 3]
    target = ext[:, :3] @ np.asarray(target_w) + ext[:, 3]
    np.testing.assert_allclose(eye, 0.0, atol=1e-5)
    np.testing.assert_allclose(target[:2], 0.0, atol=1e-5)
    assert target[2] > 0  # in front of the camera (OpenCV: z forward)
    assert k[0, 2] == k[1, 2] == 32.0
    assert (task == "take_usb_out") == (camera_view(task) != (CAMERA_EYE, CAMERA_TARGET))


@pytest.mark.slow
@pytest.mark.render
def test_render_world_sees_the_task_with_sapiens_own_camera(render_device):
    from lerobot_scvla.sim.keyframe_tasks.visuals import PART_COLOUR, camera_matrices

    world = KeyframeWorld(render=True, image_size=128)
    for name in TASK_NAMES:
        world.load(name, SPLIT_SEED_BASE["test"])
        rgb = world.render()
        k, ext = camera_matrices(world.camera)
        np.testing.assert_allclose(k, world.intrinsics, atol=1e-4)
        np.testing.assert_allclose(ext, world.extrinsics, atol=1e-5)
        blue = (rgb[..., 2].astype(int) - rgb[..., 0].astype(int)) > 60  # the moving part's colour
        assert PART_COLOUR[2] > PART_COLOUR[0] and blue.sum() >= 4, name


@pytest.mark.slow
@pytest.mark.render
def test_rendered_depth_measures_the_scene_and_masks_the_gripper(render_device):
    from lerobot_scvla.camera import back_project

    world = KeyframeWorld(render=True, image_size=96)
    world.load("close_box", SPLIT_SEED_BASE["test"])
    rgb, depth = world.render_views()
    assert depth.shape == (96, 96, 1) and depth.dtype == np.float32
    np.testing.assert_array_equal(rgb, world.render())  # the same picture
    ext = world.extrinsics.astype(np.float64)
    points = back_project(depth[..., 0].astype(np.float64), world.intrinsics.astype(np.float64))
    world_points = (points - ext[:, 3]) @ ext[:, :3]  # camera -> world
    floor = np.all(np.abs(rgb.astype(int) - (np.array(FLOOR_COLOUR) * 255).astype(int)) < 40, axis=-1)
    floor &= depth[..., 0] > 0
    assert floor.sum() > 500
    assert np.median(np.abs(world_points[floor][:, 2])) < 0.002  # the floor is at z = 0
    ids = world.camera.get_picture("Segmentation")[..., 1]  # of the picture render_views took
    gripper = np.isin(ids, [link.entity.per_scene_id for link in world.gripper.articulation.get_links()])
    seen = -world.camera.get_picture("Position")[..., 2]
    assert gripper.sum() >= 4 and np.all(seen[gripper] > 0)  # the camera sees the gripper ...
    assert np.all(depth[..., 0][gripper] == 0.0)  # ... and its depth does not: the robot masks itself
    env = SapienKeyframesEnv("close_box", image_size=96, world=world)
    obs, _ = env.reset(seed=0)
    assert obs[keys.RAW_DEPTH].shape == (96, 96, 1) and float(obs[keys.RAW_DEPTH].max()) > 0
    flat, _ = SapienKeyframesEnv("close_box", image_size=96, world=world, depth=False).reset(seed=0)
    assert keys.RAW_DEPTH not in flat


# --------------------------------------------------------------------------------------------- episodes
def test_reset_observation_state_and_seed(world):
    env = SapienKeyframesEnv("take_usb_out", world=world)
    obs, info = env.reset(seed=3)
    assert env.task_seed == SPLIT_SEED_BASE["test"] + 3 == info["task_seed"]
    assert obs[keys.PIXELS][keys.PIXELS_FRONT].shape == (128, 128, 3)
    assert obs["keyframe.index"][0] == 0 and obs["keyframe.max"][0] == 8
    state = obs[keys.RAW_STATE_PLACEHOLDER]
    home = pose_matrix(home_pose())
    back = decode_action(state, "camera", obs[keys.RAW_EXTRINSICS])
    np.testing.assert_allclose(back.position, home[:3, 3], atol=2e-3)
    assert state[9] == pytest.approx(1.0, abs=0.02)  # open at home


def test_stop_ends_and_budget_truncates(world):
    env = SapienKeyframesEnv("close_box", world=world, max_keyframes=2, pose_frame="world")
    obs, _ = env.reset(seed=0)
    _, reward, terminated, truncated, info = env.step(STOP_ACTION)
    assert terminated and not truncated and info["stopped"] and reward == 0.0
    obs, _ = env.reset(seed=0)
    hold = obs[keys.RAW_STATE_PLACEHOLDER].copy()  # stay where it is
    _, _, terminated, truncated, info = env.step(hold)
    assert not terminated and not truncated and info["arrived"] and info["keyframe_index"] == 1
    _, _, terminated, truncated, info = env.step(hold)
    assert truncated and not terminated and not info["is_success"]


def test_step_needs_its_own_reset(world):
    a = SapienKeyframesEnv("close_box", world=world)
    b = SapienKeyframesEnv("close_fridge", world=world)
    with pytest.raises(RuntimeError):
        a.step(STOP_ACTION)
    a.reset(seed=0)
    b.reset(seed=0)  # b now owns the world
    with pytest.raises(RuntimeError):
        a.step(STOP_ACTION)


@pytest.mark.parametrize("name", TASK_NAMES)
def test_demonstrator_policy_succeeds_through_the_env(world, name):
    env = SapienKeyframesEnv(name, world=world)
    policy = KeyframeDemonstratorPolicy(KeyframeDemonstratorConfig(device="cpu"))
    obs, _ = env.reset(seed=0)
    done, info, steps = False, {}, 0
    while not done:
        action = policy.select_action(_batch(obs))[0].numpy()
        obs, _, terminated, truncated, info = env.step(action)
        done, steps = terminated or truncated, steps + 1
    assert info["is_success"] and terminated, info
    assert steps <= DEMONSTRATOR_KEYFRAMES[name]
