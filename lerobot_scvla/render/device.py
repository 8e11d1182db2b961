"""Finding and checking the Vulkan device SAPIEN renders with.

On a machine with an NVIDIA driver SAPIEN finds the GPU by itself. On a CPU-only Debian machine,
``scripts/setup_vulkan.sh`` installs Mesa >= 25 lavapipe into a private folder (default
``~/.cache/lerobot_scvla/vulkan``) and writes ``env.sh`` there with the exports a process needs; the Makefile
and ``.venv/bin/activate`` apply them. The dynamic loader reads ``LD_LIBRARY_PATH`` only at process start,
so a running process cannot adopt them: probes and child processes get them through :func:`render_env`.

A process without a device may crash at exit after ``sapien.Scene()`` fails: the probe runs in a subprocess.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

SETUP_HINT = (
    "Install the software Vulkan driver with `scripts/setup_vulkan.sh` (or `make setup`), then start "
    "processes "
    'with its exports: `eval "$(scripts/setup_vulkan.sh)"` or `source .venv/bin/activate`.'
)


def vulkan_dir() -> Path:
    """Where ``scripts/setup_vulkan.sh`` puts lavapipe (``$SCVLA_VULKAN_DIR`` overrides)."""
    default = Path.home() / ".cache" / "lerobot_scvla" / "vulkan"
    return Path(os.environ.get("SCVLA_VULKAN_DIR", default)).expanduser()


def vulkan_env_file() -> Path:
    """``env.sh`` written by ``scripts/setup_vulkan.sh`` (may not exist)."""
    return vulkan_dir() / "env.sh"


def render_env(base: dict[str, str] | None = None) -> dict[str, str]:
    """``base`` (default: this process's environment) with ``env.sh``'s exports applied, as bash would.

    Returns ``base`` unchanged when ``env.sh`` does not exist (a machine with a GPU driver needs none) or when
    its exports are already in effect.
    """
    env = dict(os.environ if base is None else base)
    env_file = vulkan_env_file()
    if not env_file.is_file() or env.get("VK_ICD_FILENAMES"):
        return env
    proc = subprocess.run(
        ["bash", "-c", 'source "$1" >/dev/null && env -0', "_", str(env_file)],
        env=env,
        capture_output=True,
        check=False,
    )
    if proc.returncode != 0:
        return env
    out: dict[str, str] = {}
    for item in proc.stdout.decode().split("\0"):
        name, sep, value = item.partition("=")
        if sep:
            out[name] = value
    return out


_PROBE = r"""
import json, sys, time
t0 = time.time()
import numpy as np
import sapien
sapien.render.set_log_level("off")
try:
    scene = sapien.Scene()
except Exception as exc:  # no device
    print(json.dumps({"ok": False, "error": f"{type(exc).__name__}: {exc}"}), flush=True)
    sys.exit(3)
builder = scene.create_actor_builder()
builder.add_box_visual(half_size=[0.3, 0.3, 0.3], material=[0.8, 0.2, 0.2])
builder.build_static()
scene.set_ambient_light([0.4, 0.4, 0.4])
scene.add_directional_light([0, 0.5, -1], [1, 1, 1])
cam = scene.add_camera("probe", 64, 64, 1.0, 0.01, 10.0)
cam.set_pose(sapien.Pose([-2, 0, 0]))
scene.update_render()
cam.take_picture()
rgb = cam.get_picture("Color")
summary = sapien.render.get_device_summary()
print(json.dumps({"ok": bool(np.ptp(rgb[..., :3]) > 0), "device": summary, "seconds": time.time() - t0,
                  "error": "" if np.ptp(rgb[..., :3]) > 0 else "rendered a blank image"}), flush=True)
"""


@dataclass
class RenderProbe:
    """What :func:`probe_render_device` found.

    Attributes:
        ok: a scene rendered a non-blank picture.
        device: SAPIEN's device summary (names the Vulkan device, e.g. ``llvmpipe`` for lavapipe).
        error: why not, when ``ok`` is false.
        seconds: how long the probe took (the first render compiles shaders).
        software: the device is a CPU (lavapipe / llvmpipe) driver.
    """

    ok: bool
    device: str = ""
    error: str = ""
    seconds: float = 0.0

    @property
    def software(self) -> bool:
        """Whether the device found is Mesa's CPU driver."""
        return "llvmpipe" in self.device.lower() or "lavapipe" in self.device.lower()

    @property
    def device_name(self) -> str:
        """A one-line name of the device, from SAPIEN's summary."""
        for line in self.device.splitlines():
            if "name" in line.lower() or "llvmpipe" in line.lower():
                return line.strip()
        return self.device.strip().splitlines()[0] if self.device.strip() else ""


def probe_render_device(timeout: float = 180.0, python: str | None = None) -> RenderProbe:
    """Renders a tiny scene in a subprocess (with the lavapipe exports) and reports what happened."""
    start = time.time()
    try:
        proc = subprocess.run(
            [python or sys.executable, "-c", _PROBE],
            env=render_env(),
            capture_output=True,
            text=True,
            timeout=timeout,
        )
    except subprocess.TimeoutExpired:
        return RenderProbe(False, error=f"the render probe did not finish in {timeout:.0f} s")
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if lines:
        data = json.loads(lines[-1])
        return RenderProbe(
            bool(data.get("ok")), data.get("device", ""), data.get("error", ""), time.time() - start
        )
    tail = (proc.stderr or proc.stdout).strip().splitlines()[-3:]
    return RenderProbe(False, error=f"render probe exited {proc.returncode}: {' | '.join(tail)}")


class NoRenderDeviceError(RuntimeError):
    """Raised when SAPIEN finds no Vulkan device to render with."""


def check_render_available(exc: BaseException | None = None) -> NoRenderDeviceError:
    """A :class:`NoRenderDeviceError` that says how to fix a failed ``sapien.Scene()``."""
    cause = f" ({type(exc).__name__}: {exc})" if exc is not None else ""
    return NoRenderDeviceError(f"SAPIEN found no Vulkan device to render with{cause}. {SETUP_HINT}")
