"""A scripted oracle: a pose built from the ground truth (the privileged upper bound and the builders' seed).

The contact point is drawn on the target's affordance region (visible to the camera where possible), ``up``
is the inward normal ``-n`` and ``forward`` a random direction orthogonal to it, all in the camera's OpenCV
frame.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.scenes import PROCEDURAL, SceneKey
from lerobot_scvla.sim.labels import sample_contacts_camera
from lerobot_scvla.sim.spec import SceneSpec

if TYPE_CHECKING:
    from lerobot_scvla.sim.world import SapienWorld


def random_forward(up: NDArray[np.float64], rng: np.random.Generator) -> NDArray[np.float64]:
    """Unit vectors orthogonal to each row of ``up`` ``(N, 3)``, uniformly random about it."""
    v = rng.normal(size=up.shape)
    v -= np.sum(v * up, axis=-1, keepdims=True) * up
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def oracle_poses(
    spec: SceneSpec, rng: np.random.Generator, n: int = 1, inset: float = 0.15, visible_only: bool = True
) -> NDArray[np.float64]:
    """``(n, 9)`` oracle poses in the camera frame: contact on the region, ``up = -normal``, random forward.

    Args:
        spec: the scene.
        rng: the random stream (use ``spec.key.action_rng("oracle")`` for a reproducible one).
        n: how many poses.
        inset: keep contacts this fraction of a rectangle's half extent away from its edges.
        visible_only: prefer contact points the camera sees.
    """
    pts, nrm = sample_contacts_camera(spec, rng, n, inset, visible_only)
    up = -nrm / np.linalg.norm(nrm, axis=-1, keepdims=True)
    return np.concatenate([pts, up, random_forward(up, rng)], axis=-1)


def oracle_pose(
    spec: SceneSpec, rng: np.random.Generator | None = None, inset: float = 0.15, visible_only: bool = True
) -> NDArray[np.float64]:
    """One oracle pose (9 floats, camera frame); ``rng`` defaults to ``spec.key.action_rng("oracle")``."""
    rng = spec.key.action_rng("oracle") if rng is None else rng
    return oracle_poses(spec, rng, 1, inset, visible_only)[0]


def oracle_success(
    world: SapienWorld,
    categories: list[str],
    scenes: int,
    split: str = "test",
    seed: int = 0,
    on_scene: Callable[[int], None] | None = None,
    assets: str = PROCEDURAL,
) -> dict[str, tuple[int, float]]:
    """Per category: ``(scenes, success rate)`` of the scripted oracle on scenes ``0 .. scenes-1``.

    ``on_scene`` (e.g. a progress bar's ``update``) is called with ``1`` after each scene; ``assets`` is
    ``procedural`` or a PartNet-Mobility folder.
    """
    out = {}
    for category in categories:
        wins = 0
        for i in range(scenes):
            spec = world.load(SceneKey(category, split, seed, i), assets=assets)
            wins += world.execute(oracle_pose(spec)).success
            if on_scene is not None:
                on_scene(1)
        out[category] = (scenes, wins / scenes)
    return out
