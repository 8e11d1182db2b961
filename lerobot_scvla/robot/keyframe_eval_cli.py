r"""``scvla-eval-keyframes``: pose policies scored on the same held-out keyframes (draccus).

Usage::

    scvla-eval-keyframes --repo_id=me/so101_drawer_keyframes --episodes='[8, 9]' \
        --policies='{"SC-VLA fine-tuned": "outputs/ft/checkpoints/last/pretrained_model",
                     "ACT": "outputs/act/checkpoints/last/pretrained_model"}' \
        --results_file=docs/results/so101_keyframes.json
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

from lerobot_scvla.cli_parsing import parse_or_exit
from lerobot_scvla.dataset_io import write_json_atomic

PROG = "scvla-eval-keyframes"


@dataclass
class EvalKeyframesConfig:
    """``scvla-eval-keyframes``.

    Attributes:
        repo_id: the keyframe dataset.
        root: its local folder.
        episodes: the held-out episodes (default: all).
        policies: row name -> ``pretrained_model`` folder, in table order.
        task: the task prompt (default: each frame's recorded task).
        device: torch device.
        results_file: where the results JSON goes (none: only the table is printed).
        description: what the held-out set is, for the table's footer.
        mean_baseline_episodes: the training episodes, for a reference row that answers every keyframe with
            their mean action (none: no such row).
    """

    repo_id: str = ""
    root: str | None = None
    episodes: list[int] | None = None
    policies: dict[str, str] = field(default_factory=dict)
    task: str | None = None
    device: str = "cpu"
    results_file: str | None = None
    description: str = ""
    mean_baseline_episodes: list[int] | None = None

    def __post_init__(self) -> None:
        if not self.repo_id:
            raise ValueError("--repo_id is required (a keyframe dataset from scvla-build-keyframes).")
        if not self.policies:
            raise ValueError('--policies is required: \'{"name": "<pretrained_model folder>", ...}\'.')
        missing = {n: p for n, p in self.policies.items() if not (Path(p) / "config.json").is_file()}
        if missing:
            raise ValueError(f"No checkpoint (config.json) at {missing} (--policies).")


def run(cfg: EvalKeyframesConfig, command: list[str] | None = None) -> dict:
    """Scores every policy, prints the table, writes the results file; returns its JSON."""
    from lerobot_scvla.robot.keyframe_eval import (
        evaluate_policy,
        format_table,
        format_task_table,
        mean_pose_scores,
        results_json,
    )
    from lerobot_scvla.video_decoding import open_dataset

    dataset = open_dataset(cfg.repo_id, root=cfg.root)
    rows = [
        evaluate_policy(name, path, dataset, cfg.episodes, cfg.task, cfg.device)
        for name, path in cfg.policies.items()
    ]
    if cfg.mean_baseline_episodes:
        rows.append(mean_pose_scores(dataset, cfg.mean_baseline_episodes, cfg.episodes))
    print(format_table(rows))
    if tasks := format_task_table(rows):
        print(f"\n{tasks}")
    from lerobot_scvla.results_file import provenance

    prov = provenance()
    data = results_json(
        rows,
        command=command or [PROG, *sys.argv[1:]],
        dataset={
            "repo_id": cfg.repo_id,
            "root": cfg.root,
            "episodes": cfg.episodes,
            "keyframes": len(rows[0].keyframes) if rows else 0,
            "description": cfg.description,
        },
        commit=prov["commit"],
        created=prov["created"],
    )
    data["lock_sha256"], data["environment"] = prov["lock_sha256"], prov["environment"]
    if cfg.results_file:
        write_json_atomic(Path(cfg.results_file), data)
        print(f"Results: {cfg.results_file}")
    return data


def main(argv: list[str] | None = None) -> None:
    """Entry point: bad flags exit 2 with one line."""
    cfg = parse_or_exit(EvalKeyframesConfig, PROG, argv)
    run(cfg)
