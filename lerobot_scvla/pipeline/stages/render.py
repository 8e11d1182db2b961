"""Stage ``render``: one RGB-D picture of a SAPIEN scene, saved as a PNG (RGB beside depth)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lerobot_scvla.pipeline.stage import RunContext, stage


@dataclass
class RenderStageConfig:
    """Flags of the render stage.

    Attributes:
        image_size: square size of the rendered picture.
        seed: picks the camera pose.
    """

    image_size: int = 224
    seed: int = 0


@stage("render")
def run(cfg: RenderStageConfig, ctx: RunContext) -> dict[str, Any]:
    """Render one SAPIEN scene to a PNG."""
    from PIL import Image

    from lerobot_scvla.render.snapshot import render_demo_scene, rgbd_to_png_array

    view = render_demo_scene(cfg.image_size, cfg.seed)
    path = ctx.stage_dir("render") / "scene.png"
    Image.fromarray(rgbd_to_png_array(view)).save(path)
    hit = view.depth[..., 0] > 0
    return {
        "png": str(path),
        "rgb_std": round(float(np.std(view.rgb)), 2),
        "depth_range_m": [round(float(view.depth[hit].min()), 3), round(float(view.depth[hit].max()), 3)],
    }
