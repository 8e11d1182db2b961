"""The loader's user cache folder: loaded objects, the index and convex decompositions.

Everything here derives from the (research-only) meshes, so it lives in the user's cache, never in the
PartNet-Mobility folder (which may be read-only) nor in the repository: ``$LEROBOT_SCVLA_PARTNET_CACHE``, else
``partnet/`` under ``$LEROBOT_SCVLA_CACHE`` (else ``$XDG_CACHE_HOME/lerobot_scvla``, else
``~/.cache/lerobot_scvla``). Files are written atomically, so concurrent workers share them; an unreadable one
counts as missing.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import tempfile
from pathlib import Path
from typing import Any

PARTNET_CACHE_ENV = "LEROBOT_SCVLA_PARTNET_CACHE"
"""Overrides the folder the loader caches into."""


def partnet_cache_dir(*sub: str) -> Path:
    """The cache folder (or its subfolder ``sub``), created on demand."""
    root = os.environ.get(PARTNET_CACHE_ENV)
    if not root:
        base = os.environ.get("LEROBOT_SCVLA_CACHE") or os.path.join(
            os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "lerobot_scvla"
        )
        root = os.path.join(base, "partnet")
    path = Path(root).joinpath(*sub)
    path.mkdir(parents=True, exist_ok=True)
    return path


def digest(*parts: object) -> str:
    """A short stable hash of ``parts`` (their ``str``, or their bytes for ``bytes``)."""
    h = hashlib.sha256()
    for p in parts:
        h.update(p if isinstance(p, bytes) else str(p).encode())
        h.update(b"\0")
    return h.hexdigest()[:32]


def read_cached(path: Path) -> Any | None:
    """The object pickled at ``path``, or ``None`` (missing or unreadable)."""
    try:
        with open(path, "rb") as f:
            return pickle.load(f)
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError, TypeError, ValueError):
        return None


def write_cached(path: Path, value: Any) -> None:
    """Pickles ``value`` to ``path`` atomically (a failure to write is ignored: the cache is optional)."""
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            pickle.dump(value, f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
    except OSError:
        pass


__all__ = ["PARTNET_CACHE_ENV", "digest", "partnet_cache_dir", "read_cached", "write_cached"]
