"""Where a recording goes (the modes of ``lerobot-dataset-viz``) and the one-call entry points.

* ``spawn``: start a local Rerun viewer and stream to it;
* ``save``: write an ``.rrd`` file (open it later with ``rerun FILE.rrd``, e.g. after ``scp``);
* ``serve``: serve over gRPC plus a web viewer, for a machine without a display (connect with
  ``rerun rerun+http://HOST:GRPC_PORT/proxy`` or open ``http://HOST:WEB_PORT`` in a browser).

:func:`save_episode_recording` and :func:`save_dataset_recording` turn a rollout episode or a dataset episode
into an ``.rrd`` in one call (what the main job's recording stage and the tests use).
"""

from __future__ import annotations

import logging
import time
import uuid
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from numpy.typing import NDArray

from lerobot_scvla.viz import paths
from lerobot_scvla.viz.blueprint import dataset_blueprint, scvla_blueprint
from lerobot_scvla.viz.views import EpisodeView

logger = logging.getLogger(__name__)

Mode = Literal["spawn", "save", "serve"]
MODES: tuple[str, ...] = ("spawn", "save", "serve")
APPLICATION_ID = "scvla_viz"
DEFAULT_GRPC_PORT = 9876
DEFAULT_WEB_PORT = 9090


def how_to_open(path: str | Path) -> str:
    """The command that opens a saved recording in the Rerun viewer."""
    return f"rerun {Path(path)}"


def open_recording(
    name: str,
    mode: Mode,
    blueprint: rrb.Blueprint,
    *,
    output: str | Path | None = None,
    grpc_port: int = DEFAULT_GRPC_PORT,
    web_port: int = DEFAULT_WEB_PORT,
) -> rr.RecordingStream:
    """A new recording stream (its own id) sent where ``mode`` says, with ``blueprint`` as its default layout.

    Args:
        name: the recording's name (shown in the viewer).
        mode: ``spawn`` | ``save`` | ``serve``.
        blueprint: the default layout.
        output: the ``.rrd`` path (``save`` only).
        grpc_port: the gRPC port (``serve``).
        web_port: the web viewer's port (``serve``).

    Raises:
        ValueError: an unknown mode, or ``save`` without ``output``.
    """
    if mode not in MODES:
        raise ValueError(f"mode={mode!r}: use one of {', '.join(MODES)}.")
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=uuid.uuid4())
    if mode == "save":
        if output is None:
            raise ValueError("mode='save' needs an output path (--output FILE.rrd).")
        out = Path(output)
        out.parent.mkdir(parents=True, exist_ok=True)
        rec.save(out, default_blueprint=blueprint)
    elif mode == "spawn":
        rec.spawn()
        rec.send_blueprint(blueprint, make_active=False, make_default=True)
    else:
        # Not serve_grpc(default_blueprint=...): in rerun-sdk 0.33.1 that call can deadlock on the GIL (a
        # tokio worker frees the blueprint's numpy buffers while serve_grpc blocks on a flush holding it).
        uri = rec.serve_grpc(grpc_port=grpc_port)
        rec.send_blueprint(blueprint, make_active=False, make_default=True)
        rr.serve_web_viewer(web_port=web_port, open_browser=False, connect_to=uri)
        logger.info(
            "Serving: `rerun rerun+http://HOST:%d/proxy` (native viewer) or http://HOST:%d (browser).",
            grpc_port,
            web_port,
        )
    rec.send_recording_name(name)
    return rec


def close_recording(rec: rr.RecordingStream, mode: Mode, *, block: bool = True) -> None:
    """Flushes the stream; ``save`` finishes the file; ``serve`` keeps serving until Ctrl-C when ``block``."""
    rec.flush()
    if mode == "serve" and block:
        print("Serving the recording; press Ctrl-C to stop.", flush=True)
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
    if mode == "save":
        rec.disconnect()


def record_view(
    view: EpisodeView,
    mode: Mode = "save",
    *,
    output: str | Path | None = None,
    grpc_port: int = DEFAULT_GRPC_PORT,
    web_port: int = DEFAULT_WEB_PORT,
    block: bool = True,
) -> Path | None:
    """Logs one sample or rollout view to a new recording; returns the ``.rrd`` path in ``save`` mode."""
    from lerobot_scvla.viz.log_rollout import log_rollout
    from lerobot_scvla.viz.log_sample import log_sample

    timeline = paths.ATTEMPT_TIMELINE if view.kind == "rollout" else paths.FRAME_TIMELINE
    rec = open_recording(
        view.title, mode, scvla_blueprint(timeline), output=output, grpc_port=grpc_port, web_port=web_port
    )
    if view.kind == "rollout":
        log_rollout(rec, view)
    else:
        rec.set_time(paths.FRAME_TIMELINE, sequence=0)
        log_sample(rec, view)
    close_recording(rec, mode, block=block)
    return Path(output) if mode == "save" and output is not None else None


def save_episode_recording(
    env_log: str | Path,
    policy_log: str | Path | None,
    scene_index: int,
    out_path: str | Path,
    *,
    category: str | None = None,
    image_size: int = 224,
    render: bool = True,
    heatmaps: Mapping[int, NDArray[np.floating]] | None = None,
    png_path: str | Path | None = None,
    assets: str = "procedural",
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
    )
    out = Path(out_path)
    record_view(view, "save", output=out)
    if png_path is not None:
        from lerobot_scvla.viz.summary_png import plot_summary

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
        from lerobot_scvla.viz.summary_png import plot_summary

        plot_summary(view, png_path)
    return out
