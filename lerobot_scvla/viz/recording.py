"""Where a recording goes (the modes of ``lerobot-dataset-viz``) and the one-call entry points.

* ``spawn``: start a local Rerun viewer and stream to it;
* ``save``: write an ``.rrd`` file (open it later with ``rerun FILE.rrd``, e.g. after ``scp``);
* ``serve``: serve over gRPC plus a web viewer, for a machine without a display (connect with
  ``rerun rerun+http://HOST:GRPC_PORT/proxy`` or open ``http://HOST:WEB_PORT`` in a browser).

The one-call savers that use it are in :mod:`~lerobot_scvla.viz.exports`.
"""

from __future__ import annotations

import logging
import time
import uuid
from pathlib import Path
from typing import Literal

import rerun as rr
import rerun.blueprint as rrb

from lerobot_scvla.viz import paths
from lerobot_scvla.viz.blueprint import scvla_blueprint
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
