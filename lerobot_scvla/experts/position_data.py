"""Training samples of the position expert, from the builders' datasets (``scvla-build-dataset``).

One :class:`PositionSample` per scene (frames of the same scene share its view):

* **sparse labels** (Where2Act's interaction data): every executed contact the camera sees, projected to its
  pixel — positive for a successful pull and for a rotation failure (its point was right), negative for a
  position or a both failure; ``other`` failures (right place and angle, still failed) are left out. Every
  frame's ``action`` is a verified successful pose in the same scene, so it adds a positive too. A contact
  whose depth differs from the depth map at its pixel by more than :data:`VISIBLE_TOLERANCE` is hidden
  (behind the object or off its silhouette) and labels no pixel.
* **dense labels** (privileged, training only): the scene is regenerated from its key (category, split,
  index and seed: the frame's ``scene.seed``, or the build record's in ``meta/scvla_build.json``) and the
  target's affordance region is ray-cast through every pixel
  (:func:`lerobot_scvla.sim.labels.affordance_mask`). The regenerated camera must match the stored
  extrinsics (a wrong seed is an error, not a silent mislabelling), and a mask that does not lie on the
  stored depth (:data:`MIN_MASK_ON_DEPTH`) is dropped for that scene.

At inference the expert sees only the view; the labels never leave training.
"""

from __future__ import annotations

import logging
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla import keys
from lerobot_scvla.categories import ALL_CATEGORIES
from lerobot_scvla.experts.folds import scene_fold
from lerobot_scvla.experts.views import RGBDView
from lerobot_scvla.scenes import PROCEDURAL, SPLITS, SceneKey
from lerobot_scvla.schema import FailureCause

logger = logging.getLogger(__name__)

MIN_MASK_ON_DEPTH = 0.9
"""A dense mask is trusted when at least this fraction of its pixels have a depth return."""
VISIBLE_TOLERANCE = 0.05
"""A contact labels its pixel when its depth is within this of the depth map's there (scene units)."""
EXTRINSICS_TOLERANCE = 1e-3


@dataclass
class PositionSample:
    """One scene's view and its labels.

    Attributes:
        view: what the expert sees.
        contacts: ``(m, 2)`` ``(u, v)`` pixels of executed contacts.
        labels: ``(m,)`` 1 = the point was right, 0 = a position error.
        mask: ``(H, W)`` dense affordance labels, or ``None``.
        scene: ``(category, split, index)``.
        fold: the scene's cross-fitting fold when loaded with ``folds >= 2``, else -1.
    """

    view: RGBDView
    contacts: NDArray[np.int64]
    labels: NDArray[np.float32]
    mask: NDArray[np.bool_] | None
    scene: tuple[str, str, int]
    fold: int = -1


def contact_label(success: bool, cause: FailureCause) -> float | None:
    """1 when the contact point was right (success, rotation error), 0 for a position error, else ``None``."""
    if success or cause == FailureCause.ROTATION:
        return 1.0
    if cause in (FailureCause.POSITION, FailureCause.BOTH):
        return 0.0
    return None


def dense_mask(
    view: RGBDView, key: SceneKey, assets: str = PROCEDURAL, split_file: str = ""
) -> NDArray[np.bool_]:
    """The target's affordance region seen through each pixel of scene ``key`` (privileged).

    ``assets`` and ``split_file`` are the dataset's (its build record's).

    Raises:
        ValueError: when the regenerated camera is not the view's (the key or the seed is wrong).
    """
    from lerobot_scvla.sim.labels import affordance_mask
    from lerobot_scvla.sim.spec import make_scene_spec

    spec = make_scene_spec(key, (view.width, view.height), None, assets, split_file)
    if view.extrinsics is not None:
        err = float(np.abs(spec.camera.extrinsics - view.extrinsics).max())
        if err > EXTRINSICS_TOLERANCE:
            raise ValueError(
                f"Scene {key} regenerates a camera {err:.3g} away from the stored extrinsics: the build seed "
                "or the assets differ from the dataset's. Pass the right ones, or "
                "--dataset.dense_labels=false."
            )
    return affordance_mask(spec)


def is_visible(view: RGBDView, point: NDArray[np.floating], u: int, v: int) -> bool:
    """Whether the camera sees ``point`` at pixel ``(u, v)`` (see :data:`VISIBLE_TOLERANCE`)."""
    return bool(view.valid[v, u]) and abs(float(view.depth[v, u]) - float(point[2])) <= VISIBLE_TOLERANCE


def _scalar(value: object) -> int:
    return int(np.asarray(value).reshape(-1)[0])


def load_position_samples(
    repo_id: str,
    root: str | Path | None,
    dense_labels: bool = True,
    max_scenes: int | None = None,
    *,
    folds: int = 0,
    holdout_fold: int = -1,
) -> list[PositionSample]:
    """Reads a builder dataset into one :class:`PositionSample` per scene.

    Args:
        repo_id: the dataset's id.
        root: its folder.
        dense_labels: regenerate the scenes' affordance masks (needs their seed).
        max_scenes: keep only the first scenes (``None`` = all).
        folds: give each sample its cross-fitting fold (:func:`lerobot_scvla.experts.folds.scene_fold`;
            0 = none) and, with ``holdout_fold``, leave out that fold's scenes.
        holdout_fold: the fold left out (``-1`` = none).

    Raises:
        ValueError: when dense labels are asked for a dataset that records no scene seed.
    """
    import datasets

    from lerobot_scvla.build_info import read_build_info
    from lerobot_scvla.video_decoding import open_dataset

    datasets.disable_progress_bars()
    ds = open_dataset(repo_id, root=root, depth_output_unit="m")
    params = (read_build_info(ds.root) or {}).get("params", {})
    seed, assets = params.get("seed"), params.get("assets", PROCEDURAL)
    split_file = params.get("split_file", "")
    has_seed = keys.SCENE_SEED in ds.meta.features
    if dense_labels and seed is None and not has_seed:
        raise ValueError(
            f"{ds.root} records no scene seed (neither {keys.SCENE_SEED} nor meta/scvla_build.json) to "
            "regenerate its scenes from: pass --dataset.dense_labels=false to train on the interaction "
            "labels alone."
        )
    scene_columns = [keys.SCENE_CATEGORY, keys.SCENE_SPLIT, keys.SCENE_INDEX]
    scene_columns += [keys.SCENE_SEED] if has_seed else []
    facts = [keys.ATTEMPT_POSE, keys.ACTION, keys.ATTEMPT_SUCCESS, keys.ATTEMPT_CAUSE]
    table = ds.hf_dataset.with_format(None).select_columns(scene_columns + facts)
    groups: OrderedDict[tuple[int, ...], list[dict]] = OrderedDict()
    for i, row in enumerate(table):
        key = tuple(_scalar(row[c]) for c in scene_columns)
        groups.setdefault(key, []).append({"index": i, **row})  # type: ignore[arg-type]
    cats = list(ALL_CATEGORIES)
    samples: list[PositionSample] = []
    skipped = 0
    for group, rows in groups.items():
        cat, split, index = group[:3]
        scene_seed = group[3] if has_seed else int(seed)
        if max_scenes is not None and len(samples) >= max_scenes:
            break
        fold = -1
        if folds >= 2:
            fold = scene_fold(
                SceneKey(cats[cat], SPLITS[split], scene_seed, index), folds, assets, split_file
            )
            if fold == holdout_fold:
                continue
        first = ds[rows[0]["index"]]
        view = RGBDView.create(
            first[keys.FRONT],
            first[keys.DEPTH],
            first[keys.INTRINSICS],
            first[keys.EXTRINSICS],
            first["task"],
        )
        contacts, labels = [], []
        seen: set[tuple[int, int, float]] = set()
        for row in rows:
            label = contact_label(
                bool(_scalar(row[keys.ATTEMPT_SUCCESS])), FailureCause(_scalar(row[keys.ATTEMPT_CAUSE]))
            )
            for pose, lab in ((row[keys.ATTEMPT_POSE], label), (row[keys.ACTION], 1.0)):
                if lab is None:
                    continue
                point = np.asarray(pose, dtype=np.float64).reshape(-1)[:3]
                u, v = view.pixel_of(point)
                if is_visible(view, point, u, v) and (u, v, lab) not in seen:
                    seen.add((u, v, lab))
                    contacts.append((u, v))
                    labels.append(lab)
        mask = None
        scene = (cats[cat], SPLITS[split], index)
        if dense_labels:
            mask = dense_mask(view, SceneKey(scene[0], scene[1], scene_seed, index), assets, split_file)
            on_depth = float(view.valid[mask].mean()) if mask.any() else 1.0
            if on_depth < MIN_MASK_ON_DEPTH:
                skipped += 1
                logger.warning(
                    "Scene %s: only %.0f%% of the regenerated affordance mask lies on the stored depth; "
                    "using its interaction labels only.",
                    scene,
                    100 * on_depth,
                )
                mask = None
        samples.append(
            PositionSample(
                view,
                np.asarray(contacts, dtype=np.int64).reshape(-1, 2),
                np.asarray(labels, dtype=np.float32),
                mask,
                scene,
                fold,
            )
        )
    if skipped:
        logger.warning("%d of %d scenes had no trustworthy dense mask.", skipped, len(samples))
    return samples
