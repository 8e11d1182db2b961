"""Stage ``build``: a small train split (successes, failures, corrections) and the test scenes to evaluate."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from lerobot_scvla.pipeline.stage import RunContext, relative, stage

DEMO_TASK = "StorageFurniture,Refrigerator,Microwave,Laptop,Box,TrashCan"
"""The demo's categories: a prismatic joint and revolute joints about vertical and horizontal axes."""


@dataclass
class BuildStageConfig:
    """Flags of the build stage (the builders' own flags, at demo size).

    Attributes:
        task: the training categories (the evaluation uses their test scenes).
        seed: the scene flags' salt.
        num_success: success samples of the train split.
        num_failure: failure samples of the train split.
        corrections_per_failure: correction frames per failure.
        image_size: camera image size.
        num_workers: builder worker processes (0 = in this process).
        test_scenes: test scenes per category the evaluate stage runs (``lerobot-eval --seed=0`` picks
            scene indices ``0 .. test_scenes - 1``); recorded here with their tasks.
        test_num_success: success samples of a held-out test-split dataset (for offline accuracy figures;
            0 = none).
        test_num_failure: failure samples of that dataset.
    """

    task: str = DEMO_TASK
    seed: int = 0
    num_success: int = 300
    num_failure: int = 150
    corrections_per_failure: int = 2
    image_size: int = 96
    num_workers: int = 0
    test_scenes: int = 10
    test_num_success: int = 12
    test_num_failure: int = 12


def _build(ctx: RunContext, cfg: BuildStageConfig, split: str, num_success: int, num_failure: int) -> Any:
    from dataset_builders.build import build_dataset
    from dataset_builders.config import BuildDatasetConfig
    from lerobot_scvla.pipeline.console import progress

    bcfg = BuildDatasetConfig(
        repo_id=f"local/scvla_demo_{split}",
        root=str(ctx.stage_dir("build") / split),
        task=cfg.task,
        split=split,
        assets=ctx.assets,
        seed=cfg.seed,
        num_success=num_success,
        num_failure=num_failure,
        corrections_per_failure=cfg.corrections_per_failure,
        image_size=cfg.image_size,
        num_workers=cfg.num_workers,
        shard_size=24,
        state_placeholder=True,  # LeRobot's ACT reads observation.state; the others ignore it
        progress=False,
    )
    with progress(bcfg.num_samples, f"build {split}", "sample") as bar:
        root = build_dataset(bcfg, on_sample=bar.update)
    return bcfg, root


def _headline(result: dict[str, Any], ctx: RunContext) -> str:
    test = f", test split {relative(result['test_root'], ctx)}" if "test_root" in result else ""
    scenes = result["test_scenes"] * len(result["categories"])
    return (
        f"train split {result['train_frames']} frames ({relative(result['train_root'], ctx)}){test}; "
        f"{scenes} test scenes for evaluation"
    )


@stage("build", order=40, headline=_headline)
def run(cfg: BuildStageConfig, ctx: RunContext) -> dict[str, Any]:
    """Build a small train split with scvla-build-dataset's builder and list the test scenes."""
    import json

    from lerobot_scvla.scenes import SceneKey
    from lerobot_scvla.sim.spec import make_scene_spec
    from lerobot_scvla.video_decoding import open_dataset

    def key(category: str, index: int) -> SceneKey:
        return SceneKey(category, "test", cfg.seed, index)

    bcfg, root = _build(ctx, cfg, "train", cfg.num_success, cfg.num_failure)
    ds = open_dataset(bcfg.repo_id, root=root)
    print(f"  train split: {len(ds)} frames ({cfg.num_success} successes, {cfg.num_failure} failures x "
          f"{cfg.corrections_per_failure} corrections) at {root}")  # fmt: skip
    out: dict[str, Any] = {
        "train_root": str(root),
        "train_repo_id": bcfg.repo_id,
        "train_frames": len(ds),
        "categories": bcfg.build_categories,
        "image_size": cfg.image_size,
        "seed": cfg.seed,
        "assets": ctx.assets,
    }
    if cfg.test_num_success + cfg.test_num_failure > 0:
        tcfg, troot = _build(ctx, cfg, "test", cfg.test_num_success, cfg.test_num_failure)
        out.update({"test_root": str(troot), "test_repo_id": tcfg.repo_id})
        print(f"  test split (held-out shapes): {troot}")
    scenes = [
        {"category": c, "index": i, "task": make_scene_spec(key(c, i), (32, 32), assets=ctx.assets).task}
        for c in bcfg.build_categories
        for i in range(cfg.test_scenes)
    ]
    path = ctx.stage_dir("build") / "test_scenes.json"
    path.write_text(json.dumps(scenes, indent=1))
    print(f"  evaluation: {len(scenes)} test scenes ({cfg.test_scenes} per category, unseen shapes): {path}")
    out.update({"test_scenes": cfg.test_scenes, "test_scenes_file": str(path)})
    return out
