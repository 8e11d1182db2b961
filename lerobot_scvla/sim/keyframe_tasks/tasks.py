"""The keyframe tasks by name: each a seeded builder of a :class:`~.base.KeyframeTask`."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from lerobot_scvla.sim.keyframe_tasks import (
    close_box,
    close_fridge,
    take_usb_out,
    toilet_seat_down,
    unplug_charger,
)
from lerobot_scvla.sim.keyframe_tasks.base import KeyframeTask
from lerobot_scvla.sim.keyframe_tasks.close_box import CloseBoxTask
from lerobot_scvla.sim.keyframe_tasks.close_fridge import CloseFridgeTask
from lerobot_scvla.sim.keyframe_tasks.take_usb_out import TakeUsbOutTask
from lerobot_scvla.sim.keyframe_tasks.toilet_seat_down import ToiletSeatDownTask
from lerobot_scvla.sim.keyframe_tasks.unplug_charger import UnplugChargerTask

TASK_BUILDERS: dict[str, Callable[[Any, int], KeyframeTask]] = {
    CloseBoxTask.name: close_box.build,
    TakeUsbOutTask.name: take_usb_out.build,
    CloseFridgeTask.name: close_fridge.build,
    ToiletSeatDownTask.name: toilet_seat_down.build,
    UnplugChargerTask.name: unplug_charger.build,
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


__all__ = [
    "TASK_BUILDERS",
    "TASK_NAMES",
    "CloseBoxTask",
    "CloseFridgeTask",
    "KeyframeTask",
    "TakeUsbOutTask",
    "ToiletSeatDownTask",
    "UnplugChargerTask",
    "build_task",
]
