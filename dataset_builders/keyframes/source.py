"""A LeRobot v3.0 recording, read for keyframes: metadata, joints per episode, checks with clear errors.

Only ``meta/`` and the ``data/`` parquet files are read here (a dry run needs nothing else); the camera frames
are read by :mod:`.write` through LeRobot's own dataset class.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata
from numpy.typing import NDArray

# LeRobot's end-effector feature names (robots/so_follower/robot_kinematic_processor.py).
EE_POSITION = ("ee.x", "ee.y", "ee.z")
EE_ROTVEC = ("ee.wx", "ee.wy", "ee.wz")
EE_GRIPPER = "ee.gripper_pos"


class RecordingError(ValueError):
    """A recording that does not fit the flags: names the key or joint and the flag that maps it."""


def motor_name(feature_name: str) -> str:
    """``shoulder_pan.pos`` -> ``shoulder_pan`` (LeRobot's motor features end in ``.pos``)."""
    return feature_name.removesuffix(".pos")


def feature_names(meta: LeRobotDatasetMetadata, key: str) -> list[str] | None:
    """A feature's per-value names (a list, or LeRobot's older ``{"motors": [...]}``), or None."""
    names = meta.features[key].get("names")
    if isinstance(names, dict):
        names = next(iter(names.values()), None)
    return None if names is None else [str(n) for n in names]


@dataclass(frozen=True)
class Episode:
    """One episode's frames.

    Attributes:
        index: the episode index in the recording.
        task: its task string.
        timestamps: ``(T,)`` seconds from the episode's start.
        state: ``(T, D)`` the state feature.
        global_index: ``(T,)`` the frames' dataset-wide ``index`` (what LeRobot's dataset class is indexed
            by).
    """

    index: int
    task: str
    timestamps: NDArray[np.float64]
    state: NDArray[np.float64]
    global_index: NDArray[np.int64]


def open_recording(repo_id: str, root: str | Path | None) -> LeRobotDatasetMetadata:
    """The recording's metadata, read from ``root`` (never from the Hub).

    Raises:
        RecordingError: if ``root`` is not a LeRobot v3.0 dataset folder.
    """
    if root is not None:
        info = Path(root) / "meta" / "info.json"
        if not info.is_file():
            raise RecordingError(f"{root} is not a LeRobot dataset folder: {info} does not exist (--root).")
    meta = LeRobotDatasetMetadata(repo_id, root=root)
    version = str(meta.info.get("codebase_version", ""))
    if not version.startswith("v3"):
        raise RecordingError(
            f"{meta.root} is a LeRobot {version or 'unknown-version'} dataset; scvla-build-keyframes "
            "reads v3.0 "
            "(convert it with LeRobot's lerobot.datasets.v30.convert_dataset_v21_to_v30)."
        )
    return meta


def check_state(meta: LeRobotDatasetMetadata, state_key: str) -> list[str]:
    """The state feature's names.

    Raises:
        RecordingError: if the feature is missing or its values have no names.
    """
    if state_key not in meta.features:
        numeric = [k for k, f in meta.features.items() if f["dtype"] in ("float32", "float64")]
        raise RecordingError(
            f"The recording has no feature {state_key!r} (--state_key); its numeric features: {numeric}."
        )
    names = feature_names(meta, state_key)
    shape = tuple(meta.features[state_key]["shape"])
    if names is None:
        raise RecordingError(
            f"{state_key!r} has {shape} values but no names, so its joints cannot be matched to a "
            "URDF; record with "
            "a LeRobot robot (its features are named) or pick another --state_key."
        )
    return names


def check_camera(meta: LeRobotDatasetMetadata, camera_key: str) -> str:
    """The camera feature's dtype (``video`` or ``image``).

    Raises:
        RecordingError: if the recording has no such camera, listing the ones it has.
    """
    cameras = list(meta.camera_keys)
    if camera_key not in meta.features:
        hint = (
            f"its cameras: {cameras}; pass --camera_key=<one of them>"
            if cameras
            else "it was recorded without cameras; --dry_run=true still gives the keyframes' poses"
        )
        raise RecordingError(f"The recording has no camera feature {camera_key!r} ({hint}).")
    dtype = meta.features[camera_key]["dtype"]
    if dtype not in ("video", "image"):
        raise RecordingError(f"{camera_key!r} is a {dtype} feature, not a camera (--camera_key).")
    return dtype


def check_videos(meta: LeRobotDatasetMetadata, camera_key: str, episodes: list[int]) -> None:
    """Every episode's video file for ``camera_key`` is in the folder.

    Raises:
        RecordingError: naming the first missing file and how many are missing.
    """
    missing = sorted(
        {
            str(meta.root / meta.get_video_file_path(ep, camera_key))
            for ep in episodes
            if not (meta.root / meta.get_video_file_path(ep, camera_key)).is_file()
        }
    )
    if missing:
        raise RecordingError(
            f"The video file {missing[0]} of {camera_key!r} is missing ({len(missing)} file(s) missing in "
            f"{meta.root}): download the recording with its videos (hf download {meta.repo_id} "
            "--repo-type dataset "
            f"--local-dir {meta.root}), or use --dry_run=true for the keyframes without images."
        )


def read_episodes(meta: LeRobotDatasetMetadata, state_key: str, episodes: list[int] | None) -> list[Episode]:
    """Every asked episode's timestamps, state and global indices, from the data parquet files only.

    Raises:
        RecordingError: if an asked episode is not in the recording, or a data file is missing.
    """
    total = meta.total_episodes
    wanted = list(range(total)) if episodes is None else list(episodes)
    bad = [ep for ep in wanted if not 0 <= ep < total]
    if bad:
        raise RecordingError(f"Episodes {bad} are not in the recording (it has 0..{total - 1}; --episodes).")
    tasks = {
        int(row): str(task) for task, row in zip(meta.tasks.index, meta.tasks["task_index"], strict=True)
    }
    frames: dict[Path, pd.DataFrame] = {}
    out = []
    for ep in wanted:
        path = meta.root / meta.get_data_file_path(ep)
        if path not in frames:
            if not path.is_file():
                raise RecordingError(f"The data file {path} of episode {ep} is missing.")
            frames[path] = pd.read_parquet(
                path, columns=[state_key, "timestamp", "episode_index", "index", "task_index"]
            )
        table = frames[path]
        rows = table[table["episode_index"] == ep].sort_values("index")
        state = np.stack(rows[state_key].to_numpy()).astype(np.float64)
        task_index = int(rows["task_index"].iloc[0]) if len(rows) else 0
        out.append(
            Episode(
                index=ep,
                task=tasks.get(task_index, ""),
                timestamps=rows["timestamp"].to_numpy(dtype=np.float64),
                state=state,
                global_index=rows["index"].to_numpy(dtype=np.int64),
            )
        )
    return out
