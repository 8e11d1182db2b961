"""Small ``lerobot-record``-like datasets for the keyframe builder's tests: joints, optional camera, no Hub.

:func:`so101_pick_joints` gives an SO-101 pick-and-place in LeRobot's units (arm joints in degrees from the
middle of each range, gripper 0..100) with servo quantization; :func:`write_recording` writes episodes of any
state through LeRobot's own writer, with a camera stored as images or video when asked.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

SO101_NAMES = [
    "shoulder_pan.pos",
    "shoulder_lift.pos",
    "elbow_flex.pos",
    "wrist_flex.pos",
    "wrist_roll.pos",
    "gripper.pos",
]
# One STS3215 tick in degrees: what a servo's reading is quantized to.
TICK_DEG = 360.0 / 4095.0


@dataclass(frozen=True)
class ScriptedEpisode:
    """A scripted episode and where its keyframes are by construction.

    Attributes:
        state: ``(T, 6)`` in LeRobot's SO-101 units.
        arrivals: frames where the arm comes to rest after a move.
        grasp: the last frame before the gripper closes.
        release: the last frame before it opens.
    """

    state: NDArray[np.float64]
    arrivals: list[int]
    grasp: int
    release: int


def so101_pick_joints(seed: int = 0, hold: int = 25, move: int = 30) -> ScriptedEpisode:
    """An SO-101 pick-and-place: rest, reach, grasp, lift and carry, release, retreat; quantized to ticks."""
    rng = np.random.default_rng(seed)
    rest = np.array([0.0, -60.0, 60.0, 40.0, 0.0])
    reach = np.array([10.0, 10.0, 20.0, 60.0, -20.0]) + rng.uniform(-5, 5, 5)
    carry = np.array([-25.0, -10.0, 40.0, 50.0, 10.0]) + rng.uniform(-5, 5, 5)
    arm: list[NDArray[np.float64]] = []
    grip: list[NDArray[np.float64]] = []
    arrivals: list[int] = []

    def hold_at(pose: NDArray[np.float64], frames: int, gripper: float) -> None:
        arm.append(np.tile(pose, (frames, 1)))
        grip.append(np.full(frames, gripper))

    def move_to(start: NDArray[np.float64], end: NDArray[np.float64], gripper: float) -> None:
        s = 0.5 - 0.5 * np.cos(np.linspace(0, np.pi, move, endpoint=False))[:, None]
        arm.append(start + s * (end - start))
        grip.append(np.full(move, gripper))
        arrivals.append(sum(len(a) for a in arm))

    def gripper_to(pose: NDArray[np.float64], start: float, end: float, frames: int = 10) -> int:
        frame = sum(len(a) for a in arm)  # the segment's first frame still reads ``start``
        arm.append(np.tile(pose, (frames, 1)))
        grip.append(np.linspace(start, end, frames))
        return frame

    hold_at(rest, hold, 40.0)
    move_to(rest, reach, 40.0)
    hold_at(reach, hold, 40.0)
    grasp = gripper_to(reach, 40.0, 5.0)
    hold_at(reach, hold, 5.0)
    move_to(reach, carry, 5.0)
    hold_at(carry, hold, 5.0)
    release = gripper_to(carry, 5.0, 40.0)
    hold_at(carry, hold, 40.0)
    move_to(carry, rest, 40.0)
    hold_at(rest, hold, 40.0)
    state = np.concatenate([np.concatenate(arm), np.concatenate(grip)[:, None]], axis=1)
    state[:, :5] = np.round(state[:, :5] / TICK_DEG) * TICK_DEG
    return ScriptedEpisode(state, arrivals, grasp, release)


def write_recording(
    root: Path,
    episodes: list[NDArray[np.float64]],
    names: list[str] | None,
    *,
    repo_id: str = "local/recording",
    fps: int = 30,
    robot_type: str = "so101_follower",
    images: list[NDArray[np.uint8]] | None = None,
    camera_key: str = "observation.images.front",
    use_videos: bool = False,
    task: str = "Pick up the cube",
) -> Path:
    """Writes a recording through ``LeRobotDataset.create``: ``observation.state`` = ``action`` = the states.

    Args:
        root: the dataset folder (must not exist).
        episodes: per episode ``(T, D)`` states.
        names: the state's names (None: a feature without names).
        repo_id: the dataset's id.
        fps: frames per second.
        robot_type: the recorded robot.
        images: per episode ``(T, H, W, 3)`` frames of one camera, or None for no camera.
        camera_key: the camera's feature.
        use_videos: store the camera as video (LeRobot's encoder) instead of images.
        task: every episode's task.
    """
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dim = episodes[0].shape[1]
    features: dict = {
        "observation.state": {"dtype": "float32", "shape": (dim,), "names": names},
        "action": {"dtype": "float32", "shape": (dim,), "names": names},
    }
    if images is not None:
        h, w = images[0].shape[1:3]
        features[camera_key] = {
            "dtype": "video" if use_videos else "image",
            "shape": (h, w, 3),
            "names": ["height", "width", "channels"],
        }
    ds = LeRobotDataset.create(
        repo_id=repo_id, fps=fps, features=features, root=root, robot_type=robot_type, use_videos=use_videos
    )
    for e, state in enumerate(episodes):
        for t, row in enumerate(state.astype(np.float32)):
            frame = {"observation.state": row, "action": row, "task": task}
            if images is not None:
                frame[camera_key] = images[e][t]
            ds.add_frame(frame)
        ds.save_episode()
    ds.finalize()
    return Path(root)
