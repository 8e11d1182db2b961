"""Offline evaluation of pose policies on held-out keyframes: position, direction and gripper errors.

Every policy runs on the same frames of a keyframe dataset (``scvla-build-keyframes``) through its own
saved pre / post processors, exactly as it would on a robot, and its unnormalized action is compared with the
keyframe's recorded pose: the contact point's distance (cm), the angles between the up axes and between the
forward axes (degrees), and whether ``gripper_open`` agrees (for policies with a 7-DoF action). A policy
with the 9-float action (a simulation checkpoint that was never fine-tuned) gets no gripper score. Any
LeRobot policy whose action is the pose contract works: SC-VLA, LeRobot's ACT trained on the keyframes, ...
"""

from __future__ import annotations

import logging
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from lerobot_scvla import keys
from lerobot_scvla import pose as pose_lib

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class KeyframeScore:
    """One keyframe's errors.

    Attributes:
        episode_index: the dataset episode.
        frame_index: the frame within the episode.
        position_cm: distance between the predicted and the recorded contact point (cm; the dataset's
            units are metres).
        up_deg: angle between the predicted and the recorded up (approach) axis.
        forward_deg: angle between the predicted and the recorded forward axis.
        gripper_correct: whether the predicted gripper state is the recorded one (None without one).
        stopped: whether the policy answered the stop pose.
        task: the frame's task prompt ("" in results files written before it was recorded).
    """

    episode_index: int
    frame_index: int
    position_cm: float
    up_deg: float
    forward_deg: float
    gripper_correct: bool | None
    stopped: bool
    task: str = ""


def _angle_deg(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na < 1e-9 or nb < 1e-9:
        return 180.0
    return float(np.degrees(np.arccos(np.clip(np.dot(a, b) / (na * nb), -1.0, 1.0))))


def score_keyframe(
    predicted: NDArray[np.float64],
    recorded: NDArray[np.float64],
    episode_index: int,
    frame_index: int,
    task: str = "",
) -> KeyframeScore:
    """The errors of one predicted action against the recorded one (both unnormalized)."""
    predicted = np.asarray(predicted, dtype=np.float64)
    recorded = np.asarray(recorded, dtype=np.float64)
    stopped = bool(pose_lib.is_stop(predicted[: pose_lib.POSE_DIM]))
    gripper = None
    if len(predicted) > pose_lib.POSE_DIM and len(recorded) > pose_lib.POSE_DIM:
        gripper = bool((predicted[pose_lib.POSE_DIM] > 0.5) == (recorded[pose_lib.POSE_DIM] > 0.5))
    return KeyframeScore(
        episode_index=episode_index,
        frame_index=frame_index,
        position_cm=float(np.linalg.norm(predicted[:3] - recorded[:3]) * 100.0),
        up_deg=_angle_deg(predicted[pose_lib.UP], recorded[pose_lib.UP]),
        forward_deg=_angle_deg(predicted[pose_lib.FORWARD], recorded[pose_lib.FORWARD]),
        gripper_correct=gripper,
        stopped=stopped,
        task=task,
    )


@dataclass(frozen=True)
class PolicyScores:
    """A policy's scores over the evaluated keyframes.

    Attributes:
        name: the row's name.
        policy_path: the checkpoint.
        policy_type: its LeRobot policy type.
        action_dim: its action's width (9, or 10 with the gripper).
        keyframes: one score per evaluated keyframe.
    """

    name: str
    policy_path: str
    policy_type: str
    action_dim: int
    keyframes: list[KeyframeScore]

    def summary(self) -> dict[str, Any]:
        """Means and medians over the keyframes (the table's row)."""
        pos = np.array([k.position_cm for k in self.keyframes])
        up = np.array([k.up_deg for k in self.keyframes])
        fwd = np.array([k.forward_deg for k in self.keyframes])
        grip = [k.gripper_correct for k in self.keyframes if k.gripper_correct is not None]
        return {
            "name": self.name,
            "policy_type": self.policy_type,
            "keyframes": len(self.keyframes),
            "position_cm_mean": float(pos.mean()) if len(pos) else None,
            "position_cm_median": float(np.median(pos)) if len(pos) else None,
            "up_deg_mean": float(up.mean()) if len(up) else None,
            "forward_deg_mean": float(fwd.mean()) if len(fwd) else None,
            "gripper_accuracy": float(np.mean(grip)) if grip else None,
            "stopped": int(sum(k.stopped for k in self.keyframes)),
        }

    def by_task_and_index(self) -> dict[str, dict[int, list[KeyframeScore]]]:
        """The keyframes grouped by task, then by their index in the episode (``frame_index``), sorted."""
        groups: dict[str, dict[int, list[KeyframeScore]]] = {}
        for k in sorted(self.keyframes, key=lambda k: (k.task, k.frame_index)):
            groups.setdefault(k.task, {}).setdefault(k.frame_index, []).append(k)
        return groups

    def to_json(self) -> dict[str, Any]:
        """The row with its per-keyframe scores."""
        return {
            **self.summary(),
            "policy_path": self.policy_path,
            "action_dim": self.action_dim,
            "per_keyframe": [asdict(k) for k in self.keyframes],
        }


def episode_rows(dataset: Any, episodes: list[int] | None) -> list[int]:
    """The rows of ``episodes`` (all for None; unknown episodes have none), from the episodes' index ranges.

    No frame is read or decoded to find them.
    """
    if episodes is None:
        return list(range(len(dataset)))
    table = dataset.meta.episodes
    rows: list[int] = []
    known = range(dataset.meta.total_episodes)
    for episode in sorted(set(int(e) for e in episodes) & set(known)):
        start, end = int(table[episode]["dataset_from_index"]), int(table[episode]["dataset_to_index"])
        rows.extend(range(start, end))
    return rows


def _observation(item: dict[str, Any], input_keys: list[str], task: str | None) -> dict[str, Any]:
    obs: dict[str, Any] = {key: item[key][None] for key in input_keys}
    obs["task"] = [task if task is not None else str(item.get("task", ""))]
    return obs


def evaluate_policy(
    name: str,
    policy_path: str | Path,
    dataset: Any,
    episodes: list[int] | None = None,
    task: str | None = None,
    device: str = "cpu",
) -> PolicyScores:
    """Scores one policy on the keyframes of ``episodes`` (default: all) of a keyframe dataset.

    Args:
        name: the row's name.
        policy_path: a ``pretrained_model`` folder.
        dataset: the keyframe ``LeRobotDataset``.
        episodes: the held-out episodes.
        task: the task prompt (default: each frame's recorded task).
        device: torch device.
    """
    from lerobot_scvla.robot.policy_loading import load_policy

    policy, pre, post = load_policy(policy_path, device)
    input_keys = [k for k in policy.config.input_features if k in dataset.features]
    cameras = [k for k, f in policy.config.input_features.items() if f.type.name == "VISUAL"]
    if cameras and not any(k in dataset.features for k in cameras):
        raise KeyError(
            f"{name}: the policy reads the camera(s) {cameras}, which the keyframe dataset lacks (its "
            f"features: {sorted(dataset.features)}); build the keyframes with --rename_map onto the policy's "
            "camera key."
        )
    scores = []
    with torch.no_grad():
        for i in episode_rows(dataset, episodes):
            item = dataset[i]
            episode = int(item["episode_index"])
            policy.reset()
            obs = _observation(item, input_keys, task)
            action = post(policy.select_action(pre(obs)))
            predicted = action.reshape(-1).detach().cpu().numpy().astype(np.float64)
            recorded = item[keys.ACTION].numpy().astype(np.float64)
            frame = int(item.get("keyframe.frame_index", item["frame_index"]))
            scores.append(score_keyframe(predicted, recorded, episode, frame, obs["task"][0]))
    dim = int(policy.config.output_features[keys.ACTION].shape[0])
    return PolicyScores(name, str(policy_path), str(policy.config.type), dim, scores)


def mean_pose_scores(dataset: Any, train_episodes: list[int], episodes: list[int] | None) -> PolicyScores:
    """The reference row: every keyframe answered with the training keyframes' mean action.

    The pose's directions are the mean directions (normalized); the gripper, the majority state. A policy
    that does not beat it has learned nothing about the image.
    """
    train = [
        dataset[i][keys.ACTION].numpy().astype(np.float64) for i in episode_rows(dataset, train_episodes)
    ]
    test = []
    for i in episode_rows(dataset, episodes):
        item = dataset[i]
        frame = int(item.get("keyframe.frame_index", item["frame_index"]))
        task = str(item.get("task", ""))
        test.append((int(item["episode_index"]), frame, task, item[keys.ACTION].numpy().astype(np.float64)))
    if not train:
        raise ValueError(f"No keyframe of the training episodes {train_episodes} is in the dataset.")
    mean = np.mean(train, axis=0)
    if len(mean) > pose_lib.POSE_DIM:
        mean[pose_lib.POSE_DIM] = float(mean[pose_lib.POSE_DIM] > 0.5)
    scores = [score_keyframe(mean, action, ep, frame, task) for ep, frame, task, action in test]
    return PolicyScores("Mean training keyframe (reference)", "", "mean", len(mean), scores)


def format_table(rows: list[PolicyScores]) -> str:
    """A Markdown table of the rows' summaries."""

    def fmt(value: float | None, spec: str) -> str:
        return "n/a" if value is None else format(value, spec)

    lines = [
        "| policy | type | keyframes | position error (cm), mean / median | up error (°) | forward error (°) "
        "| gripper accuracy |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        s = row.summary()
        lines.append(
            f"| {s['name']} | {s['policy_type']} | {s['keyframes']} | {fmt(s['position_cm_mean'], '.1f')} / "
            f"{fmt(s['position_cm_median'], '.1f')} | {fmt(s['up_deg_mean'], '.1f')} | "
            f"{fmt(s['forward_deg_mean'], '.1f')} | {fmt(s['gripper_accuracy'], '.2f')} |"
        )
    return "\n".join(lines)


def format_task_table(rows: list[PolicyScores]) -> str:
    """Per policy and task, the median position error and the gripper accuracy at each keyframe index.

    Empty when the keyframes carry fewer than two tasks (the overall table says it all).
    """
    if len({k.task for row in rows for k in row.keyframes}) < 2:
        return ""

    def per_index(summaries: list[dict[str, Any]], key: str, spec: str) -> str:
        return " / ".join("n/a" if s[key] is None else format(s[key], spec) for s in summaries)

    lines = [
        "| policy | task | keyframes | position error (cm), median, by keyframe index | gripper accuracy, by "
        "keyframe index |",
        "|---|---|---|---|---|",
    ]
    for row in rows:
        for task, groups in row.by_task_and_index().items():
            summaries = [replace(row, keyframes=scores).summary() for scores in groups.values()]
            n = sum(s["keyframes"] for s in summaries)
            position = per_index(summaries, "position_cm_median", ".1f")
            gripper = per_index(summaries, "gripper_accuracy", ".2f")
            lines.append(f"| {row.name} | {task or 'n/a'} | {n} | {position} | {gripper} |")
    return "\n".join(lines)


RESULTS_KIND = "keyframe_eval"


def results_json(
    rows: list[PolicyScores], *, command: list[str], dataset: dict[str, Any], commit: str | None, created: str
) -> dict[str, Any]:
    """A keyframe evaluation's results file: provenance, the held-out set, every row with its keyframes."""
    return {
        "kind": RESULTS_KIND,
        "command": command,
        "commit": commit or "",
        "created": created,
        "dataset": dataset,
        "rows": [row.to_json() for row in rows],
    }


def render_results_table(data: dict[str, Any]) -> str:
    """A keyframe evaluation's results file as the docs' Markdown table (``scvla-results-tables``)."""
    rows = [
        PolicyScores(
            r["name"],
            r["policy_path"],
            r["policy_type"],
            int(r["action_dim"]),
            [KeyframeScore(**k) for k in r["per_keyframe"]],
        )
        for r in data["rows"]
    ]
    ds = data.get("dataset", {})
    footer = (
        f"\n{ds.get('keyframes', '?')} held-out keyframes of "
        f"{len(ds['episodes']) if ds.get('episodes') else 'all the'} episodes: "
        f"{ds.get('description', '')} (commit `{str(data.get('commit', ''))[:12]}`, "
        f"`{' '.join(data.get('command', []))}`, {str(data.get('created', ''))[:10]}).\n"
    )
    tasks = format_task_table(rows)
    return format_table(rows) + "\n" + (f"\n{tasks}\n" if tasks else "") + footer
