"""The per-episode summary of a keyframe build: printed as a table and saved as JSON.

The JSON holds, per episode, its frame and keyframe counts and gripper events, and per keyframe its frame,
time, reasons, gripper command and value, the recorded joints and the end effector's pose in the robot's base
frame (position in metres, rotation matrix), plus SC-VLA's 9-float pose when a camera calibration is given.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from dataset_builders.keyframes.extract import EpisodeKeyframes
from lerobot_scvla.dataset_io import write_json_atomic
from lerobot_scvla.robot.camera_calibration import CameraCalibration, tool_pose_9


def episode_summary(result: EpisodeKeyframes, camera: CameraCalibration | None) -> dict[str, Any]:
    """One episode's summary (JSON-ready)."""
    keyframes = []
    for sample in result.samples:
        entry: dict[str, Any] = {
            "frame_index": sample.keyframe.frame_index,
            "timestamp": round(sample.timestamp, 4),
            "reasons": list(sample.keyframe.reasons),
            "gripper_open": sample.keyframe.gripper_open,
            "gripper_value": round(sample.gripper_value, 3),
            "observation_frame": sample.observation_frame,
            "joints": [round(float(v), 4) for v in sample.joints],
            "base_position_m": [round(float(v), 5) for v in sample.base_from_tool[:3, 3]],
            "base_rotation": np.round(sample.base_from_tool[:3, :3], 5).tolist(),
        }
        if camera is not None:
            entry["pose_camera"] = [
                round(float(v), 5) for v in tool_pose_9(sample.base_from_tool, camera.camera_from_base)
            ]
        keyframes.append(entry)
    return {
        "episode_index": result.episode.index,
        "task": result.episode.task,
        "frames": int(len(result.episode.state)),
        "keyframes": len(result.samples),
        "gripper_events": {"close": result.grasps, "open": result.releases},
        "keyframe_list": keyframes,
    }


def write_summary(path: Path, header: dict[str, Any], episodes: list[dict[str, Any]]) -> None:
    """Saves ``{**header, "episodes": [...], "totals": {...}}`` atomically."""
    totals = {
        "episodes": len(episodes),
        "frames": sum(e["frames"] for e in episodes),
        "keyframes": sum(e["keyframes"] for e in episodes),
        "gripper_close": sum(e["gripper_events"]["close"] for e in episodes),
        "gripper_open": sum(e["gripper_events"]["open"] for e in episodes),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomic(path, {**header, "totals": totals, "episodes": episodes})


def format_summary(episodes: list[dict[str, Any]]) -> str:
    """The summary as a table: one row per episode."""
    lines = [f"{'episode':>7}  {'frames':>6}  {'keyframes':>9}  {'close':>5}  {'open':>4}  reasons"]
    for e in episodes:
        reasons: dict[str, int] = {}
        for k in e["keyframe_list"]:
            for r in k["reasons"]:
                reasons[r] = reasons.get(r, 0) + 1
        text = ", ".join(f"{r} {n}" for r, n in sorted(reasons.items()))
        lines.append(
            f"{e['episode_index']:>7}  {e['frames']:>6}  {e['keyframes']:>9}  "
            f"{e['gripper_events']['close']:>5}  "
            f"{e['gripper_events']['open']:>4}  {text}"
        )
    return "\n".join(lines)
