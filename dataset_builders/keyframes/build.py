"""``scvla-build-keyframes``' job: read, check, extract, summarize, write."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from lerobot.utils.constants import HF_LEROBOT_HOME
from tqdm import tqdm

from dataset_builders.keyframes.config import BuildKeyframesConfig
from dataset_builders.keyframes.extract import PoseSource, extract_episode, resolve_layout, urdf_joints_for
from dataset_builders.keyframes.source import (
    RecordingError,
    check_camera,
    check_state,
    check_videos,
    open_recording,
    read_episodes,
)
from dataset_builders.keyframes.summary import episode_summary, format_summary, write_summary
from dataset_builders.keyframes.write import write_keyframe_dataset
from lerobot_scvla import keys
from lerobot_scvla.results_file import provenance

logger = logging.getLogger(__name__)


def build_keyframes(cfg: BuildKeyframesConfig) -> dict[str, Any]:
    """Runs the build (or the dry run) and returns the summary it saved.

    Raises:
        RecordingError: for a recording that does not fit the flags (the message names the key and the flag).
        FileExistsError: if the output exists and ``--overwrite`` is off.
    """
    meta = open_recording(cfg.repo_id, cfg.root)
    names = check_state(meta, cfg.state_key)
    episodes_wanted = list(range(meta.total_episodes)) if cfg.episodes is None else list(cfg.episodes)
    image_key = cfg.rename_map.get(cfg.camera_key, keys.FRONT)
    try:
        camera = cfg.camera()
    except ValueError as exc:
        raise RecordingError(str(exc)) from exc
    if not cfg.dry_run:
        check_camera(meta, cfg.camera_key)
        if meta.features[cfg.camera_key]["dtype"] == "video":
            check_videos(meta, cfg.camera_key, episodes_wanted)
    layout = resolve_layout(names, cfg, urdf_joints_for(cfg, names, meta.robot_type))
    poses = PoseSource(layout, cfg, meta.robot_type)
    episodes = read_episodes(meta, cfg.state_key, episodes_wanted)
    results = [extract_episode(ep, poses, cfg) for ep in tqdm(episodes, desc="keyframes", unit="episode")]
    output_root = None
    if not cfg.dry_run:
        output_root = Path(cfg.output_root) if cfg.output_root else HF_LEROBOT_HOME / str(cfg.output_repo_id)
        write_keyframe_dataset(
            meta,
            results,
            output_repo_id=str(cfg.output_repo_id),
            output_root=output_root,
            camera_key=cfg.camera_key,
            image_key=image_key,
            state_key=cfg.state_key,
            camera=camera if cfg.pose_frame == "camera" else None,
            task=cfg.task,
            overwrite=cfg.overwrite,
        )
    summaries = [episode_summary(r, camera) for r in results]
    header = {
        "source": {
            "repo_id": cfg.repo_id,
            "root": str(meta.root),
            "robot_type": meta.robot_type,
            "fps": meta.fps,
        },
        "output": None if output_root is None else {"repo_id": cfg.output_repo_id, "root": str(output_root)},
        "dry_run": cfg.dry_run,
        "pose_source": "ee_features" if layout.ee_columns is not None else "forward_kinematics",
        "urdf": None if poses.kinematics is None else str(poses.kinematics.urdf_path),
        "tool_link": None if poses.kinematics is None else poses.kinematics.tool_link,
        "joint_units": str(cfg.joint_units),
        "arm_joints": layout.arm_joints,
        "pose_frame": cfg.pose_frame if camera is not None else "base",
        "camera_calibration": None if camera is None else camera.to_json(),
        "rule": vars(cfg.keyframes),
        "commit": provenance()["commit"],
    }
    path = cfg.resolved_summary_path(output_root)
    write_summary(path, header, summaries)
    print(format_summary(summaries))
    print(f"Summary: {path}")
    return {**header, "episodes": summaries, "summary_path": str(path)}
