"""``scvla-doctor``: checks that this machine can run SC-VLA's main job, and says how to fix what it cannot.

Prints one line per check (versions of Python, lerobot, torch, sapien, rerun; OpenCV's build; the render
device; whether LeRobot discovers the plugin) and one ``fix:`` line per problem. Exits non-zero when something
the main job needs is missing.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata as md
import sys
import traceback
from collections.abc import Callable
from dataclasses import dataclass

DIST_NAME = "lerobot_policy_scvla"


@dataclass
class Check:
    """One line of the doctor's report.

    Attributes:
        name: what was checked.
        ok: whether it passed.
        detail: what was found.
        fix: how to fix it (only when not ok).
        required: whether the main job needs it (a failed required check makes the exit code non-zero).
    """

    name: str
    ok: bool
    detail: str
    fix: str = ""
    required: bool = True


def _version(dist: str) -> str | None:
    try:
        return md.version(dist)
    except md.PackageNotFoundError:
        return None


def check_python() -> Check:
    """Python >= 3.12 (LeRobot 0.6.1 needs it)."""
    v = sys.version_info
    ok = v >= (3, 12)
    return Check(
        "python",
        ok,
        f"{v.major}.{v.minor}.{v.micro} at {sys.executable}",
        "" if ok else "Use Python 3.12: `make setup` makes a 3.12 venv in .venv.",
    )


def check_package(dist: str, module: str, wanted: str, required: bool = True) -> Check:
    """That ``module`` imports, and the installed version of ``dist``."""
    version = _version(dist)
    try:
        importlib.import_module(module)
    except Exception as exc:  # noqa: BLE001 - report any import failure
        return Check(
            dist,
            False,
            f"{version or 'not installed'}: import {module} failed: {exc}",
            f"pip install '{wanted}' (or `make setup`).",
            required,
        )
    return Check(dist, True, version or "?", required=required)


def check_opencv() -> Check:
    """Which ``cv2`` wins: LeRobot's headless build should, and sapien's GUI ``opencv-python`` be absent."""
    gui, headless = _version("opencv-python"), _version("opencv-python-headless")
    try:
        import cv2

        detail = f"cv2 {cv2.__version__} (headless {headless or '-'}, gui {gui or '-'})"
    except Exception as exc:  # noqa: BLE001
        return Check(
            "opencv",
            False,
            f"import cv2 failed: {exc}",
            "pip uninstall -y opencv-python && pip install --force-reinstall --no-deps "
            "'opencv-python-headless>=4.9,<4.14' (scripts/bootstrap.sh does this).",
        )
    if gui:
        return Check(
            "opencv",
            False,
            detail + ": sapien's GUI build overwrites LeRobot's headless cv2",
            "pip uninstall -y opencv-python && pip install --force-reinstall --no-deps "
            "'opencv-python-headless>=4.9,<4.14'",
            required=False,
        )
    return Check("opencv", True, detail)


def check_plugin() -> Check:
    """That LeRobot's own plugin discovery finds and imports the shim, registering both configs."""
    if _version(DIST_NAME) is None:
        return Check(
            "plugin",
            False,
            f"distribution {DIST_NAME} is not installed",
            "pip install -e . (or `make setup`) from the repository root.",
        )
    try:
        importlib.import_module(DIST_NAME)
    except Exception:  # noqa: BLE001
        tb = traceback.format_exc().strip().replace("\n", "\n      ")
        return Check(
            "plugin",
            False,
            f"import {DIST_NAME} failed:\n      {tb}",
            "Fix the import error above; LeRobot only logs it and then ignores the plugin.",
        )
    from lerobot.configs import PreTrainedConfig
    from lerobot.envs.configs import EnvConfig
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()
    policies, envs = PreTrainedConfig.get_known_choices(), EnvConfig.get_known_choices()
    missing = [n for n, reg in (("scvla", policies), ("sapien_articulated", envs)) if n not in reg]
    if missing:
        return Check(
            "plugin",
            False,
            f"registered but LeRobot does not know {missing}",
            f"Reinstall: pip install -e . (the distribution name must stay {DIST_NAME}).",
        )
    return Check(
        "plugin", True, f"{DIST_NAME} discovered: --policy.type=scvla, --env.type=sapien_articulated"
    )


def check_render(timeout: float) -> Check:
    """That SAPIEN renders a non-blank picture (in a subprocess, with the lavapipe exports)."""
    from lerobot_scvla.render.device import SETUP_HINT, probe_render_device

    probe = probe_render_device(timeout=timeout)
    if not probe.ok:
        return Check("render", False, f"no Vulkan device: {probe.error}", SETUP_HINT)
    kind = "software (lavapipe)" if probe.software else "hardware"
    return Check(
        "render", True, f"{kind}: {probe.device_name or probe.device.strip()} ({probe.seconds:.1f} s)"
    )


def check_video() -> list[Check]:
    """The video decoder SC-VLA gives LeRobot, and whether it decodes AV1, H.264 and HEVC (a clip each)."""
    from lerobot_scvla.video_decoding import FFMPEG_FIX, decoder_report

    backend, torchcodec_error, codecs = decoder_report()
    bad = [c for c in codecs if not c.ok]
    detail = f"{backend} decodes " + ", ".join(f"{c.codec} {'ok' if c.ok else 'NO'}" for c in codecs)
    if bad:
        detail += "; " + "; ".join(f"{c.codec}: {c.detail}" for c in bad)
    fix = (
        "Reinstall PyAV, whose wheel carries FFmpeg's decoders: pip install --force-reinstall av "
        "(or `make setup`); or set SCVLA_VIDEO_BACKEND to the other backend."
    )
    video = Check("video", not bad, detail, fix, required=False)
    if torchcodec_error is None:
        return [
            video,
            Check("torchcodec", True, "loads FFmpeg's libraries; used for decoding", required=False),
        ]
    faster = Check(
        "torchcodec", False, f"not used: {torchcodec_error}; {backend} decodes instead", FFMPEG_FIX, False
    )
    return [video, faster]


def run_checks(render: bool = True, render_timeout: float = 180.0) -> list[Check]:
    """All checks, in report order."""
    checks: list[Callable[[], Check]] = [
        check_python,
        lambda: check_package("lerobot", "lerobot", "lerobot>=0.6.1,<0.7"),
        lambda: check_package("torch", "torch", "torch>=2.7,<2.12"),
        lambda: check_package("sapien", "sapien", "sapien>=3.0.3,<3.1"),
        lambda: check_package("rerun-sdk", "rerun", "rerun-sdk>=0.24,<0.34", required=False),
        lambda: check_package("transformers", "transformers", "transformers>=5.4,<5.6"),
        check_opencv,
        check_plugin,
    ]
    if render:
        checks.append(lambda: check_render(render_timeout))
    found = [c() for c in checks]
    return found + check_video()


def format_report(checks: list[Check]) -> str:
    """The report text: one line per check, a ``fix:`` line under each problem."""
    lines = []
    for c in checks:
        mark = "ok  " if c.ok else ("FAIL" if c.required else "warn")
        lines.append(f"[{mark}] {c.name:<12} {c.detail}")
        if not c.ok and c.fix:
            lines.append(f"       fix: {c.fix}")
    bad = [c.name for c in checks if not c.ok and c.required]
    lines.append("all required checks passed" if not bad else f"{len(bad)} required check(s) failed: {bad}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``scvla-doctor``."""
    parser = argparse.ArgumentParser(prog="scvla-doctor", description=__doc__.splitlines()[0])
    parser.add_argument("--no-render", action="store_true", help="skip the render-device probe")
    parser.add_argument("--render-timeout", type=float, default=180.0, help="seconds for the render probe")
    args = parser.parse_args(argv)
    import torch  # noqa: F401  # imported first so version lines appear even when a later import is slow

    checks = run_checks(render=not args.no_render, render_timeout=args.render_timeout)
    print(format_report(checks))
    return 0 if all(c.ok or not c.required for c in checks) else 1


if __name__ == "__main__":
    sys.exit(main())
