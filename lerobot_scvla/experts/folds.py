"""Cross-fitting folds of a training split, by object shape.

The slow system's correction samples are relabelled with the position expert that runs at test time
(``scvla-relabel-dataset``). An expert trained on the very scenes it relabels would give better candidates
there than it gives on unseen test scenes, so each fold's failures are relabelled by an expert trained on the
other folds (``scvla-train-position-expert --dataset.folds=k --dataset.holdout_fold=i``).

A fold is a function of the scene's ``(category, shape id)``, not of its index: every scene of one
PartNet-Mobility object (one object, several views and start states) falls in the same fold, so the fold's
expert has never seen that object. Procedural scenes each draw their own shape, so they spread evenly.
"""

from __future__ import annotations

import hashlib

from lerobot_scvla.scenes import PROCEDURAL, SceneKey


def shape_fold(category: str, shape_id: int, folds: int) -> int:
    """The fold (``0 .. folds - 1``) of shape ``shape_id`` of ``category``; stable across processes."""
    if folds < 1:
        raise ValueError(f"folds must be >= 1, got {folds}.")
    digest = hashlib.blake2b(f"fold/{category}/{int(shape_id)}".encode(), digest_size=8).digest()
    return int.from_bytes(digest, "little") % folds


def scene_fold(key: SceneKey, folds: int, assets: str = PROCEDURAL, split_file: str = "") -> int:
    """The fold of the scene ``key`` names: its object's :func:`shape_fold`."""
    from lerobot_scvla.sim.spec import scene_shape_id

    return shape_fold(key.category, scene_shape_id(key, assets, split_file), folds)


def check_fold(folds: int, holdout_fold: int) -> None:
    """Raises a ``ValueError`` naming the fix when ``holdout_fold`` is not a fold of ``folds``.

    ``folds = 0`` (or 1) with ``holdout_fold = -1`` means no cross-fitting.
    """
    if folds < 0:
        raise ValueError(f"folds={folds} must be >= 0 (0 = no cross-fitting).")
    if folds <= 1:
        if holdout_fold != -1:
            raise ValueError(f"holdout_fold={holdout_fold} needs folds >= 2 (got folds={folds}).")
        return
    if not 0 <= holdout_fold < folds:
        raise ValueError(f"holdout_fold={holdout_fold} must be in 0..{folds - 1} with folds={folds}.")


__all__ = ["check_fold", "scene_fold", "shape_fold"]
