"""The keyframe tasks by name: each a seeded builder of a :class:`~.base.KeyframeTask`."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from lerobot_scvla.sim.keyframe_tasks import close_box, take_usb_out
from lerobot_scvla.sim.keyframe_tasks.base import KeyframeTask
from lerobot_scvla.sim.keyframe_tasks.close_box import CloseBoxTask
from lerobot_scvla.sim.keyframe_tasks.take_usb_out import TakeUsbOutTask

TASK_BUILDERS: dict[str, Callable[[Any, int], KeyframeTask]] = {
    CloseBoxTask.name: close_box.build,
    TakeUsbOutTask.name: take_usb_out.build,
}
"""``name -> build(scene, seed)``."""

TASK_NAMES = tuple(TASK_BUILDERS)


def build_task(name: str, scene: Any, seed: int) -> KeyframeTask:
    """Builds task ``name`` in ``scene`` from ``seed``.

    Raises:
        KeyError: for an unknown task name.
    """
    if name not in TASK_BUILDERS:
        raise KeyError(f"Unknown keyframe task {name!r}; known: {', '.join(TASK_NAMES)}.")
    return TASK_BUILDERS[name](scene, seed)


__all__ = ["TASK_BUILDERS", "TASK_NAMES", "CloseBoxTask", "KeyframeTask", "TakeUsbOutTask", "build_task"]
