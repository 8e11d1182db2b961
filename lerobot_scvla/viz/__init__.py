"""SC-VLA in Rerun: dataset samples and rollout episodes in 3-D, and a PNG summary for those without a viewer.

* :mod:`~lerobot_scvla.viz.views`: what is shown, as plain data (:class:`EpisodeView`).
* :mod:`~lerobot_scvla.viz.log_sample`: dataset frames → entities (SC-VLA samples in 3-D; any LeRobot
  dataset as images and curves, like ``lerobot-dataset-viz``).
* :mod:`~lerobot_scvla.viz.log_rollout`: rollout-log records → a per-attempt timeline, with the images
  regenerated from the scene key.
* :mod:`~lerobot_scvla.viz.blueprint`: the default layouts. :mod:`~lerobot_scvla.viz.paths`: entity paths.
* :mod:`~lerobot_scvla.viz.recording`: spawn / save / serve. :mod:`~lerobot_scvla.viz.exports`: the one-call
  savers of an episode (``.rrd`` and PNG).
* :mod:`~lerobot_scvla.viz.summary_png`: the matplotlib summary. :mod:`~lerobot_scvla.viz.cli`: ``scvla-viz``.

Heavy imports (rerun, matplotlib, SAPIEN, LeRobot) happen when a function is used, not on import.
"""

from __future__ import annotations

from typing import Any

_EXPORTS = {
    "save_episode_recording": "lerobot_scvla.viz.exports",
    "save_dataset_recording": "lerobot_scvla.viz.exports",
    "record_view": "lerobot_scvla.viz.recording",
    "load_dataset": "lerobot_scvla.viz.exports",
    "record_dataset_episode": "lerobot_scvla.viz.exports",
    "open_recording": "lerobot_scvla.viz.recording",
    "how_to_open": "lerobot_scvla.viz.recording",
    "summary_png": "lerobot_scvla.viz.exports",
    "sample_summary_png": "lerobot_scvla.viz.exports",
    "plot_summary": "lerobot_scvla.viz.summary_png",
    "rollout_view": "lerobot_scvla.viz.log_rollout",
    "list_episodes": "lerobot_scvla.viz.log_rollout",
    "pick_episode": "lerobot_scvla.viz.log_rollout",
    "log_rollout": "lerobot_scvla.viz.log_rollout",
    "sample_view": "lerobot_scvla.viz.log_sample",
    "log_sample": "lerobot_scvla.viz.log_sample",
    "log_dataset_episode": "lerobot_scvla.viz.log_sample",
    "scvla_blueprint": "lerobot_scvla.viz.blueprint",
    "dataset_blueprint": "lerobot_scvla.viz.blueprint",
    "EpisodeView": "lerobot_scvla.viz.views",
    "AttemptView": "lerobot_scvla.viz.views",
    "CameraFrame": "lerobot_scvla.viz.views",
    "Candidates": "lerobot_scvla.viz.views",
}


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        import importlib

        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'lerobot_scvla.viz' has no attribute {name!r}")


__all__ = sorted(_EXPORTS)
