"""Stage ``visualize``: one evaluated episode as a Rerun recording (and a PNG), with how to open it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from lerobot_scvla.pipeline.stage import RunContext, relative, stage


@dataclass
class VisualizeStageConfig:
    """Flags of the visualize stage.

    Attributes:
        scene_index: the episode's scene index (default: a corrected success, else a failure, else any).
        category: its category (with ``scene_index``).
    """

    scene_index: int | None = None
    category: str | None = None


def _headline(result: dict[str, Any], ctx: RunContext) -> str:
    return f"episode {result['category']} scene {result['scene_index']}: {relative(result['png'], ctx)}"


@stage("visualize", order=70, headline=_headline)
def run(cfg: VisualizeStageConfig, ctx: RunContext) -> dict[str, Any]:
    """Save a recording of one fast + slow episode (poses, failures, candidates, prompts and answers)."""
    from pathlib import Path

    from lerobot_scvla.viz import how_to_open, pick_episode, save_episode_recording

    ev = ctx.results.get("evaluate") or {}
    env_log = ev.get("fast_slow_env_log")
    if not env_log or not Path(env_log).is_file():
        raise RuntimeError("The visualize stage needs the evaluate stage's fast + slow rollout log.")
    policy_log = ev.get("fast_slow_policy_log")
    policy_log = policy_log if policy_log and Path(policy_log).is_file() else None
    if cfg.scene_index is None:
        episode = pick_episode(env_log)
        scene_index, category = episode.scene_index, episode.category
    else:
        scene_index, category = cfg.scene_index, cfg.category
    here = ctx.stage_dir("visualize")
    rrd, png = here / "episode.rrd", here / "episode.png"
    save_episode_recording(
        env_log, policy_log, scene_index, rrd, category=category, image_size=ev["image_size"], png_path=png,
        assets=ctx.assets,
    )  # fmt: skip
    print(f"  episode {category} scene {scene_index}: {rrd} (open with `{how_to_open(rrd)}`), summary {png}")
    return {"rrd": str(rrd), "png": str(png), "scene_index": scene_index, "category": category}
