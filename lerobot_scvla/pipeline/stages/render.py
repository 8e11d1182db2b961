"""Stage ``render``: one scene of every category of the assets, RGB above depth, as a contact-sheet PNG."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lerobot_scvla.pipeline.stage import RunContext, relative, stage


@dataclass
class RenderStageConfig:
    """Flags of the render stage.

    Attributes:
        image_size: square size of each rendered view.
        split: the split the scenes come from.
        scene_index: the scene index rendered for each category.
        seed: the scene flags' salt.
    """

    image_size: int = 160
    split: str = "test"
    scene_index: int = 0
    seed: int = 0


def _headline(result: dict[str, Any], ctx: RunContext) -> str:
    png = relative(result["png"], ctx)
    return f"{result['categories']} categories (min RGB std {result['min_rgb_std']}): {png}"


@stage("render", order=20, headline=_headline)
def run(cfg: RenderStageConfig, ctx: RunContext) -> dict[str, Any]:
    """Render a scene of each category with SAPIEN on this machine's Vulkan device."""
    from PIL import Image

    from lerobot_scvla.pipeline.console import progress
    from lerobot_scvla.render.contact_sheet import contact_sheet
    from lerobot_scvla.scenes import SceneKey
    from lerobot_scvla.sim.sources import categories_with_assets
    from lerobot_scvla.sim.world import get_world

    world = get_world(render=True, image_size=cfg.image_size)
    categories = categories_with_assets(ctx.assets, cfg.split)
    rgbs, depths, captions = [], [], []
    with progress(len(categories), "render", "scene") as bar:
        for category in categories:
            spec = world.load(SceneKey(category, cfg.split, cfg.seed, cfg.scene_index), assets=ctx.assets)
            view = world.render()
            rgbs.append(view.rgb)
            depths.append(view.depth)
            captions.append(f"{category}: {spec.task}")
            bar.update()
    path = ctx.stage_dir("render") / "scenes.png"
    Image.fromarray(contact_sheet(rgbs, depths, captions)).save(path)
    return {
        "png": str(path),
        "categories": len(rgbs),
        "min_rgb_std": round(min(float(np.std(r)) for r in rgbs), 2),
    }
