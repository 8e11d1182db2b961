"""Which video decoder SC-VLA's processes give LeRobot, chosen once and quietly.

LeRobot 0.6.1 picks a decoder each time a ``LeRobotDataset`` is opened without ``video_backend``: it imports
torchcodec and, where torchcodec cannot load FFmpeg's shared libraries (a fresh Debian machine has none),
logs the whole loader error (five tracebacks, one per FFmpeg version tried) and falls back to PyAV, once per
dataset opened, in every process. ``make setup`` links the FFmpeg libraries of PyAV's wheel for torchcodec
(``scripts/bootstrap.sh``, docs/setup.md); wherever torchcodec still does not load, SC-VLA probes it once
per process, without logging, and passes the result explicitly: to every ``LeRobotDataset`` the library
opens (:func:`open_dataset`, :func:`video_backend`) and to ``lerobot-train`` (``--dataset.video_backend``).
PyAV decodes AV1 (what ``lerobot-record`` writes), H.264 and HEVC with its own FFmpeg; torchcodec, where it
loads, is preferred because it is faster. ``SCVLA_VIDEO_BACKEND=pyav|torchcodec`` overrides the choice.
``scvla-doctor`` reports it (:func:`decoder_report`).
"""

from __future__ import annotations

import contextlib
import functools
import os
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

BACKENDS = ("torchcodec", "pyav")
ENV_VAR = "SCVLA_VIDEO_BACKEND"
# Debian 12's FFmpeg 5 libraries, which torchcodec loads (it supports FFmpeg 4 to 8).
FFMPEG_FIX = (
    "optional, for faster decoding with torchcodec: install FFmpeg's shared libraries, e.g. on Debian 12 "
    "'apt-get install libavcodec59 libavformat59 libavutil57 libavdevice59 libavfilter8 libswscale6 "
    "libswresample4' (Debian 13: 'apt-get install libavcodec61 libavformat61 libavutil59 libavdevice61 "
    "libavfilter10 libswscale8 libswresample5')"
)
# Codec name -> (PyAV encoder used to write a probe clip, LeRobot's vcodec name).
PROBE_CODECS = {"AV1": "libsvtav1", "H.264": "h264", "HEVC": "hevc"}


@functools.cache
def torchcodec_error() -> str | None:
    """Why torchcodec cannot be used here (``None`` when it loads), found once per process without logging."""
    import importlib.util

    if importlib.util.find_spec("torchcodec") is None:
        return "torchcodec is not installed"
    try:
        import torchcodec  # noqa: F401
    except (ImportError, OSError, RuntimeError) as err:
        missing = sorted(set(re.findall(r"(lib\w+\.so\.\d+): cannot open shared object", str(err))))
        why = f"none of {', '.join(missing)} found" if missing else type(err).__name__
        return f"torchcodec cannot load FFmpeg's shared libraries ({why})"
    return None


@functools.cache
def video_backend() -> str:
    """The decoder to pass as ``video_backend``: ``torchcodec`` where it loads, else ``pyav``.

    Raises:
        ValueError: if ``SCVLA_VIDEO_BACKEND`` names an unknown backend, or torchcodec where it cannot load.
    """
    asked = os.environ.get(ENV_VAR, "").strip()
    if asked:
        if asked not in BACKENDS:
            raise ValueError(f"{ENV_VAR}={asked!r} is not a video backend; use one of {BACKENDS}.")
        if asked == "torchcodec" and torchcodec_error() is not None:
            raise ValueError(f"{ENV_VAR}=torchcodec, but {torchcodec_error()}; fix: {FFMPEG_FIX}.")
        return asked
    return "torchcodec" if torchcodec_error() is None else "pyav"


def open_dataset(repo_id: str, root: str | Path | None = None, **kwargs: Any) -> Any:
    """``LeRobotDataset(repo_id, root=root, **kwargs)`` with :func:`video_backend` unless one is given."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    kwargs.setdefault("video_backend", video_backend())
    return LeRobotDataset(repo_id, root=root, **kwargs)


@dataclass(frozen=True)
class CodecCheck:
    """Whether :func:`video_backend` decodes one codec: a probe clip written and read back through LeRobot."""

    codec: str
    ok: bool
    detail: str


def _probe_codec(codec: str, vcodec: str, folder: Path, backend: str) -> CodecCheck:
    """Writes an 8-frame 64x64 clip with LeRobot's encoder and decodes its frame 3 with LeRobot's decoder."""
    import numpy as np
    import torch
    from lerobot.configs.video import RGBEncoderConfig
    from lerobot.datasets.video_utils import decode_video_frames, encode_video_frames

    try:
        frames = folder / codec.replace(".", "")
        frames.mkdir()
        from PIL import Image

        for i in range(8):
            img = np.full((64, 64, 3), 40 + 20 * i, dtype=np.uint8)
            Image.fromarray(img).save(frames / f"frame-{i:06d}.png")
        video = folder / f"{frames.name}.mp4"
        encode_video_frames(frames, video, fps=10, video_encoder=RGBEncoderConfig(vcodec=vcodec, g=2))
        out = decode_video_frames(video, [0.3], tolerance_s=1e-3, backend=backend)
        value = float(torch.as_tensor(out).float().mean()) * (255.0 if out.dtype.is_floating_point else 1.0)
        if abs(value - 100.0) > 8.0:
            return CodecCheck(codec, False, f"decoded frame 3 reads {value:.0f}, written as 100")
        return CodecCheck(codec, True, f"written with {vcodec}, frame decoded by {backend}")
    except Exception as err:  # noqa: BLE001  (any failure is the answer of this check)
        text = str(err).strip().splitlines()
        return CodecCheck(codec, False, f"{type(err).__name__}: {text[0] if text else ''}"[:200])


@contextlib.contextmanager
def _native_stderr_silenced():
    """Sends file descriptor 2 to /dev/null meanwhile: the encoders' C libraries print banners there."""
    import sys

    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def decoder_report() -> tuple[str, str | None, list[CodecCheck]]:
    """The chosen backend, why torchcodec is not used (or ``None``), and a decode check per codec."""
    backend = video_backend()
    with tempfile.TemporaryDirectory(prefix="scvla-video-") as tmp, _native_stderr_silenced():
        checks = [_probe_codec(c, v, Path(tmp), backend) for c, v in PROBE_CODECS.items()]
    return backend, torchcodec_error(), checks
