"""The keyframe dataset, through LeRobot's writer: one frame per keyframe, one episode per source episode.

Features (docs/contracts.md, "Keyframe datasets"):

* ``observation.images.front``: the image of the previous keyframe (the episode's first frame for the first);
* ``action``: 10 floats, SC-VLA's pose ``[point, up, forward]`` in the camera frame (or the base frame with
  ``--pose_frame=base``) and ``gripper_open`` (1 open, 0 closed);
* ``observation.state``: the recorded state at the image's frame, with its names;
* ``keyframe.frame_index`` / ``keyframe.observation_frame``: the source frames, ``keyframe.reasons``: a bit
  mask (1 grasp, 2 release, 4 pause, 8 last).

The dataset is written in a temporary folder beside the output and renamed when complete, so an interrupted
build leaves no half dataset (rerun the same command).
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import numpy as np
from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from dataset_builders.keyframes.extract import EpisodeKeyframes
from dataset_builders.keyframes.source import RecordingError, feature_names
from lerobot_scvla import keys
from lerobot_scvla.dataset_io import replace_dir
from lerobot_scvla.robot.camera_calibration import CameraCalibration, tool_pose_9
from lerobot_scvla.robot.keyframes import GRASP, LAST, PAUSE, RELEASE
from lerobot_scvla.video_decoding import open_dataset, video_backend

ACTION_NAMES = ["px", "py", "pz", "ux", "uy", "uz", "fx", "fy", "fz", "gripper_open"]
REASON_BITS = {GRASP: 1, RELEASE: 2, PAUSE: 4, LAST: 8}
KEYFRAME_FRAME = "keyframe.frame_index"
KEYFRAME_OBSERVATION = "keyframe.observation_frame"
KEYFRAME_REASONS = "keyframe.reasons"


def reason_mask(reasons: tuple[str, ...]) -> int:
    """The reasons as a bit mask (:data:`REASON_BITS`)."""
    return sum(REASON_BITS[r] for r in set(reasons))


def keyframe_features(
    meta: LeRobotDatasetMetadata, camera_key: str, image_key: str, state_key: str
) -> dict[str, Any]:
    """The keyframe dataset's features."""
    camera = meta.features[camera_key]
    shape = tuple(camera["shape"])
    return {
        image_key: {
            "dtype": "image",
            "shape": shape,
            "names": camera.get("names") or ["height", "width", "channels"],
        },
        keys.ACTION: {"dtype": "float32", "shape": (len(ACTION_NAMES),), "names": ACTION_NAMES},
        keys.OBS_STATE_PLACEHOLDER: {
            "dtype": "float32",
            "shape": tuple(meta.features[state_key]["shape"]),
            "names": feature_names(meta, state_key),
        },
        KEYFRAME_FRAME: {"dtype": "int64", "shape": (1,), "names": None},
        KEYFRAME_OBSERVATION: {"dtype": "int64", "shape": (1,), "names": None},
        KEYFRAME_REASONS: {"dtype": "int64", "shape": (1,), "names": None},
    }


def _image(item: dict[str, Any], key: str) -> np.ndarray:
    """LeRobot's decoded frame (C, H, W floats in [0, 1]) as H, W, C uint8."""
    image = item[key].numpy() if hasattr(item[key], "numpy") else np.asarray(item[key])
    if image.ndim == 3 and image.shape[0] in (1, 3):
        image = np.transpose(image, (1, 2, 0))
    if image.dtype != np.uint8:
        image = np.clip(np.rint(image * 255.0), 0, 255).astype(np.uint8)
    return image


def write_keyframe_dataset(
    meta: LeRobotDatasetMetadata,
    results: list[EpisodeKeyframes],
    *,
    output_repo_id: str,
    output_root: Path,
    camera_key: str,
    image_key: str,
    state_key: str,
    camera: CameraCalibration | None,
    task: str | None,
    overwrite: bool,
) -> Path:
    """Writes the keyframe dataset and returns its folder.

    Raises:
        FileExistsError: if ``output_root`` exists and ``overwrite`` is off.
        RecordingError: if a decoded frame is not the frame asked for.
    """
    if output_root.exists() and not overwrite:
        raise FileExistsError(f"{output_root} exists; pass --overwrite=true to replace it (--output_root).")
    source = open_dataset(meta.repo_id, root=meta.root, video_backend=video_backend())
    features = keyframe_features(meta, camera_key, image_key, state_key)
    tmp = output_root.with_name(f".{output_root.name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.parent.mkdir(parents=True, exist_ok=True)
    out = LeRobotDataset.create(
        repo_id=output_repo_id,
        fps=meta.fps,
        features=features,
        root=tmp,
        robot_type=meta.robot_type,
        use_videos=False,
    )
    state_shape = features[keys.OBS_STATE_PLACEHOLDER]["shape"]
    for result in results:
        if not result.samples:
            continue
        for sample in result.samples:
            item = source[int(sample.observation_global_index)]
            if int(item["index"]) != sample.observation_global_index:
                raise RecordingError(
                    f"Frame {sample.observation_global_index} of {meta.repo_id} decoded as frame "
                    f"{int(item['index'])}: the recording's 'index' column is not its row order."
                )
            pose = tool_pose_9(sample.base_from_tool, None if camera is None else camera.camera_from_base)
            action = np.concatenate([pose, [1.0 if sample.keyframe.gripper_open else 0.0]]).astype(np.float32)
            state = np.asarray(item[state_key], dtype=np.float32).reshape(state_shape)
            out.add_frame(
                {
                    image_key: _image(item, camera_key),
                    keys.ACTION: action,
                    keys.OBS_STATE_PLACEHOLDER: state,
                    KEYFRAME_FRAME: np.array([sample.keyframe.frame_index], dtype=np.int64),
                    KEYFRAME_OBSERVATION: np.array([sample.observation_frame], dtype=np.int64),
                    KEYFRAME_REASONS: np.array([reason_mask(sample.keyframe.reasons)], dtype=np.int64),
                    "task": task or result.episode.task,
                }
            )
        out.save_episode()
    out.finalize()
    replace_dir(tmp, output_root)
    return output_root
