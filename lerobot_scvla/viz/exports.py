"""One-call entry points: a rollout episode or a dataset episode to an ``.rrd`` and a PNG summary.

:func:`save_episode_recording` and :func:`save_dataset_recording` write an ``.rrd`` in one call (what the main
job's visualize stage and the tests use); :func:`summary_png` and :func:`sample_summary_png` the PNG alone.
They sit above :mod:`~lerobot_scvla.viz.recording` (where a recording goes) and
:mod:`~lerobot_scvla.viz.summary_png` (the drawing), which do not import each other.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.camera import DEFAULT_IMAGE_SIZE
from lerobot_scvla.viz.blueprint import dataset_blueprint
from lerobot_scvla.viz.recording import (
    DEFAULT_GRPC_PORT,
    DEFAULT_WEB_PORT,
    Mode,
    close_recording,
    open_recording,
    record_view,
)
from lerobot_scvla.viz.summary_png import plot_summary
from lerobot_scvla.viz.views import EpisodeView


def save_episode_recording(
    env_log: str | Path,
    policy_log: str | Path | None,
    scene_index: int,
    out_path: str | Path,
    *,
    category: str | None = None,
    image_size: int = DEFAULT_IMAGE_SIZE,
    render: bool = True,
    heatmaps: Mapping[int, NDArray[np.floating]] | None = None,
    png_path: str | Path | None = None,
    assets: str = "procedural",
    split_file: str = "",
) -> Path:
    """Saves one evaluated episode of a rollout log as an ``.rrd`` (and, if asked, its PNG summary).

    The images are regenerated: the scene is rendered from its key and each logged pose re-executed.

    Args:
        env_log: the env's rollout log (``--env.rollout_log``).
        policy_log: the policy's rollout log (``--policy.rollout_log``), or ``None``.
        scene_index: the episode's scene index.
        out_path: the ``.rrd`` to write.
        category: the category, when the log holds this scene index in several.
        image_size: the env's image size (``--env.image_size``; the log does not record it).
        render: render with the SAPIEN world (needs Vulkan); ``False`` shows geometry only.
        heatmaps: optional position-expert heat maps ``(H, W)`` by attempt index.
        png_path: also write the matplotlib summary there.
        assets: the env's ``--env.assets`` (not in the log).
        split_file: the env's ``--env.split_file`` (not in the log).

    Returns:
        ``out_path``.

    Raises:
        lerobot_scvla.viz.log_rollout.RolloutLogError: the log lacks the scene or names it ambiguously.
    """
    from lerobot_scvla.viz.log_rollout import rollout_view

    view = rollout_view(
        env_log,
        policy_log,
        scene_index,
        category=category,
        image_size=image_size,
        render=render,
        heatmaps=heatmaps,
        assets=assets,
        split_file=split_file,
    )
    out = Path(out_path)
    record_view(view, "save", output=out)
    if png_path is not None:
        plot_summary(view, png_path)
    return out


def load_dataset(
    repo_id: str, root: str | Path | None, episode_index: int, depth_unit: str = "m"
) -> Any:  # a LeRobotDataset
    """One episode of a LeRobot dataset (local ``root``, or the Hub cache), depth in ``depth_unit``."""
    from lerobot_scvla.video_decoding import open_dataset

    return open_dataset(repo_id, root=root, episodes=[episode_index], depth_output_unit=depth_unit)


def record_dataset_episode(
    dataset: Any,
    mode: Mode = "save",
    *,
    output: str | Path | None = None,
    seed: int | None = None,
    heatmaps: Mapping[int, NDArray[np.floating]] | None = None,
    grpc_port: int = DEFAULT_GRPC_PORT,
    web_port: int = DEFAULT_WEB_PORT,
    block: bool = True,
) -> EpisodeView | None:
    """Logs a loaded dataset episode to a new recording; returns the last SC-VLA sample's view, if any."""
    from lerobot_scvla.viz.log_sample import log_dataset_episode

    episodes = getattr(dataset, "episodes", None)
    name = f"{dataset.repo_id} · episode {episodes[0] if episodes else 0}"
    rec = open_recording(
        name, mode, dataset_blueprint(dataset.features), output=output, grpc_port=grpc_port, web_port=web_port
    )
    view = log_dataset_episode(rec, dataset, seed=seed, heatmaps=heatmaps)
    close_recording(rec, mode, block=block)
    return view


def save_dataset_recording(
    repo_id: str,
    root: str | Path | None,
    episode_index: int,
    out_path: str | Path,
    *,
    seed: int | None = None,
    png_path: str | Path | None = None,
) -> Path:
    """Saves one dataset episode as an ``.rrd`` (and an SC-VLA sample's PNG summary, if asked)."""
    dataset = load_dataset(repo_id, root, episode_index)
    out = Path(out_path)
    view = record_dataset_episode(dataset, "save", output=out, seed=seed)
    if png_path is not None:
        if view is None:
            raise ValueError(
                f"{repo_id} is not an SC-VLA dataset: the PNG summary draws SC-VLA samples only."
            )
        plot_summary(view, png_path)
    return out


def summary_png(
    env_log: str | Path,
    policy_log: str | Path | None,
    scene_index: int,
    out_path: str | Path,
    *,
    category: str | None = None,
    image_size: int = DEFAULT_IMAGE_SIZE,
    render: bool = True,
    assets: str = "procedural",
    split_file: str = "",
) -> Path:
    """The PNG summary of one evaluated episode of a rollout log (images regenerated, as for the ``.rrd``)."""
    from lerobot_scvla.viz.log_rollout import rollout_view

    view = rollout_view(
        env_log,
        policy_log,
        scene_index,
        category=category,
        image_size=image_size,
        render=render,
        assets=assets,
        split_file=split_file,
    )
    return plot_summary(view, out_path)


def sample_summary_png(
    repo_id: str,
    root: str | Path | None,
    episode_index: int,
    out_path: str | Path,
    *,
    seed: int | None = None,
) -> Path:
    """The PNG summary of an SC-VLA dataset episode (its last frame)."""
    from lerobot_scvla.viz.log_sample import (
        build_assets,
        build_seed,
        build_split_file,
        is_scvla_features,
        sample_view,
    )

    ds = load_dataset(repo_id, root, episode_index)
    if not is_scvla_features(ds.features):
        raise ValueError(f"{repo_id} is not an SC-VLA dataset: the PNG summary draws SC-VLA samples only.")
    if seed is None:
        seed = build_seed(ds.root)
    item = ds[len(ds) - 1]
    view = sample_view(
        item,
        title=f"{repo_id} · episode {episode_index}",
        seed=0 if seed is None else seed,
        assets=build_assets(ds.root),
        split_file=build_split_file(ds.root),
    )
    return plot_summary(view, out_path)
