"""Opt-in convex decomposition of a mesh file with CoACD (``pip install coacd``), cached per file.

By default a mesh file is one convex hull, as SAPIEN's URDF loader builds it for these objects. With
``collision="coacd"`` (:func:`~lerobot_scvla.sim.partnet.load_partnet_object`, or
``LEROBOT_SCVLA_PARTNET_COLLISION=coacd``) each file is split into the convex parts CoACD finds, so concave
parts (a handle's arch, a drawer's tray) collide and ray-cast as they look. A decomposition is computed once
and cached in the user cache folder (:mod:`.cache`), keyed by the mesh's vertices, triangles and the
parameters.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.sim.partnet.cache import digest, partnet_cache_dir
from lerobot_scvla.sim.partnet.errors import PartNetError

COACD_THRESHOLD = 0.05
"""CoACD's concavity threshold (its default; smaller gives more, finer parts)."""
COACD_MAX_HULLS = 16
"""At most this many convex parts per mesh file."""
COLLISIONS = ("hull", "coacd")
"""The collision models: one hull per mesh file (SAPIEN's), or a CoACD decomposition."""


def coacd_parts(
    path: Path, vertices: NDArray[np.float64], triangles: NDArray[np.int64]
) -> list[NDArray[np.float64]]:
    """The convex parts' vertices of one mesh (its file's coordinates, scaled), from the cache or CoACD.

    Raises:
        PartNetError: if ``coacd`` is not installed (the message says how to install it).
    """
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    f = np.ascontiguousarray(triangles, dtype=np.int32)
    key = digest("coacd", COACD_THRESHOLD, COACD_MAX_HULLS, v.tobytes(), f.tobytes())
    cached = partnet_cache_dir("coacd") / f"{key}.npz"
    if cached.is_file():
        try:
            with np.load(cached) as data:
                return [data[k] for k in sorted(data.files, key=lambda s: int(s[1:]))]
        except (OSError, ValueError, KeyError):
            pass
    try:
        import coacd
    except ImportError:
        raise PartNetError(
            "collision='coacd' needs the coacd package: pip install 'lerobot_policy_scvla[coacd]' "
            "(or pip install coacd), or use the default collision='hull'."
        ) from None
    coacd.set_log_level("error")
    parts = coacd.run_coacd(
        coacd.Mesh(v, f), threshold=COACD_THRESHOLD, max_convex_hull=COACD_MAX_HULLS, seed=0
    )
    out = [np.asarray(pv, dtype=np.float64) for pv, _ in parts if len(pv) >= 4] or [v]
    tmp = cached.with_name(cached.stem + ".tmp.npz")
    np.savez(tmp, **{f"p{k}": p for k, p in enumerate(out)})
    tmp.replace(cached)
    return out


__all__ = ["COACD_MAX_HULLS", "COACD_THRESHOLD", "COLLISIONS", "coacd_parts"]
