"""Dataset frames → Rerun entities: SC-VLA samples in 3-D, and any LeRobot dataset as images and curves.

* An **SC-VLA sample** (the :mod:`lerobot_scvla.schema` features) becomes an :class:`EpisodeView`: the camera
  under its pinhole and pose, depth as a point cloud, the executed attempt and the verified action as arrows,
  the expert candidates, the affordance region where the scene can be regenerated, and the facts as text.
* **Any LeRobot dataset** is shown as ``lerobot-dataset-viz`` shows it: every camera key as an image (depth
  keys as depth images), every vector feature as scalar curves over ``frame_index``, and the task text.

Features an SC-VLA dataset carries beyond the schema are shown the generic way too.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
from numpy.typing import NDArray

from lerobot_scvla import keys, schema
from lerobot_scvla.build_info import read_build_info
from lerobot_scvla.categories import ALL_CATEGORIES
from lerobot_scvla.scenes import PROCEDURAL, SPLITS, SceneKey
from lerobot_scvla.schema import CandidateSource, FailureCause
from lerobot_scvla.viz import entities, paths
from lerobot_scvla.viz.views import AttemptView, CameraFrame, Candidates, EpisodeView

logger = logging.getLogger(__name__)

SCVLA_REQUIRED = (keys.FRONT, keys.INTRINSICS, keys.EXTRINSICS, keys.ATTEMPT_POSE)
"""A dataset with these features is drawn as SC-VLA samples (in 3-D); any other as a plain dataset."""

META_KEYS = ("index", "episode_index", "frame_index", "timestamp", "task_index")
"""Bookkeeping columns that are not drawn as curves."""


# ---------------------------------------------------------------------------------------------- frames
def _numpy(value: Any) -> Any:
    if hasattr(value, "detach"):
        return value.detach().cpu().numpy()
    return value


def to_hwc_uint8(image: Any) -> NDArray[np.uint8]:
    """An image as ``(H, W, C)`` uint8, from LeRobot's ``(C, H, W)`` float in [0, 1] or an HWC array."""
    arr = np.asarray(_numpy(image))
    if arr.ndim == 3 and arr.shape[0] in (1, 3, 4) and arr.shape[-1] not in (1, 3, 4):
        arr = np.transpose(arr, (1, 2, 0))
    if arr.dtype != np.uint8:
        arr = (np.clip(arr.astype(np.float64), 0.0, 1.0) * 255.0).round().astype(np.uint8)
    return arr


def to_hw_depth(depth: Any, unit: str = "m") -> NDArray[np.float32]:
    """A depth map as ``(H, W)`` float32 metres, from CHW, HWC or HW in ``unit`` (``m`` or ``mm``)."""
    arr = np.asarray(_numpy(depth), dtype=np.float32)
    arr = arr.reshape(arr.shape[-2:]) if arr.ndim == 3 and arr.shape[0] == 1 else arr.reshape(arr.shape[:2])
    return arr * np.float32(1e-3) if unit == "mm" else arr


def _vec(frame: Mapping[str, Any], key: str, default: Any = None) -> NDArray[np.float64] | None:
    if key not in frame:
        return default
    return np.asarray(_numpy(frame[key]), dtype=np.float64)


def _int(frame: Mapping[str, Any], key: str, default: int) -> int:
    v = _vec(frame, key)
    return default if v is None or v.size == 0 else int(round(float(v.reshape(-1)[0])))


def is_scvla_features(features: Mapping[str, Any]) -> bool:
    """Whether a dataset (its ``features`` or a frame's keys) follows the SC-VLA schema."""
    return all(k in features for k in SCVLA_REQUIRED)


def scene_key_of(frame: Mapping[str, Any], seed: int) -> SceneKey | None:
    """The scene key a frame names (``scene.category`` / ``scene.split`` / ``scene.index``).

    The frame's own ``scene.seed`` wins; ``seed`` is for datasets built before the schema stored it.
    """
    if keys.SCENE_INDEX not in frame:
        return None
    if keys.SCENE_SEED in frame:
        seed = _int(frame, keys.SCENE_SEED, seed)
    cats, idx = list(ALL_CATEGORIES), _int(frame, keys.SCENE_INDEX, -1)
    cat, split = _int(frame, keys.SCENE_CATEGORY, -1), _int(frame, keys.SCENE_SPLIT, -1)
    if idx < 0 or not 0 <= cat < len(cats) or not 0 <= split < len(SPLITS):
        return None
    return SceneKey(cats[cat], SPLITS[split], seed, idx)


def regenerate_scene(
    key: SceneKey, cam: CameraFrame, atol: float = 1e-3, assets: str = PROCEDURAL, split_file: str = ""
) -> tuple[Any, str]:
    """Scene ``key`` drawn again, if it regenerates with the frame's camera.

    The scene is drawn again from its key (pure geometry, no rendering) at the frame's image size; it is the
    frame's scene only if the regenerated camera extrinsics equal the frame's (a wrong seed would differ).
    ``assets`` is the dataset's (:func:`build_assets`): the camera alone does not tell a procedural object
    from a PartNet one; so is ``split_file`` (:func:`build_split_file`), which picks a PartNet split's
    objects.

    Returns:
        ``(spec, "")``, or ``(None, why not)``.
    """
    from lerobot_scvla.sim.spec import make_scene_spec

    try:
        spec = make_scene_spec(key, (cam.width, cam.height), assets=assets, split_file=split_file)
    except ValueError as exc:  # no generator or object for the category
        return None, str(exc)
    if not np.allclose(spec.camera.extrinsics, cam.extrinsics, atol=atol):
        return None, f"scene {key} does not regenerate this camera (another seed or asset source?)"
    return spec, ""


def regenerate_affordance(
    key: SceneKey, cam: CameraFrame, atol: float = 1e-3, assets: str = PROCEDURAL, split_file: str = ""
) -> tuple[NDArray[np.bool_] | None, str]:
    """The affordance mask of scene ``key``, if it regenerates with the frame's camera.

    The scene comes from :func:`regenerate_scene`.

    Returns:
        ``(mask or None, why)``.
    """
    from lerobot_scvla.sim.labels import affordance_mask

    spec, why_not = regenerate_scene(key, cam, atol, assets, split_file)
    if spec is None:
        return None, f"affordance unknown: {why_not}"
    return affordance_mask(spec), f"affordance regenerated from scene {key}"


def _build_params(root: str | Path | None) -> dict[str, Any]:
    """The generation parameters in a dataset's build record (``{}`` when it has none or it is unreadable).

    The record is read with :func:`~lerobot_scvla.build_info.read_build_info`.
    """
    if root is None:
        return {}
    try:
        info = read_build_info(root)
    except (OSError, ValueError):
        return {}
    params = info.get("params") if isinstance(info, dict) else None
    return params if isinstance(params, dict) else {}


def build_assets(root: str | Path | None) -> str:
    """The ``--assets`` a dataset was built with, from ``meta/scvla_build.json`` (default ``procedural``)."""
    assets = _build_params(root).get("assets")
    return str(assets) if assets and (assets == PROCEDURAL or Path(assets).is_dir()) else PROCEDURAL


def build_split_file(root: str | Path | None) -> str:
    """The ``--split_file`` a dataset was built with, from ``meta/scvla_build.json`` (default: none)."""
    split_file = _build_params(root).get("split_file")
    return str(split_file) if split_file and Path(split_file).is_file() else ""


def build_seed(root: str | Path | None) -> int | None:
    """The scene seed a dataset was built with, from ``meta/scvla_build.json`` when the builder wrote it."""
    try:
        return int(_build_params(root)["seed"])
    except (KeyError, TypeError, ValueError):
        return None


def sample_view(
    frame: Mapping[str, Any],
    *,
    title: str = "SC-VLA sample",
    seed: int | None = 0,
    depth_unit: str = "m",
    affordance: NDArray[np.bool_] | None = None,
    heatmap: NDArray[np.floating] | None = None,
    assets: str = PROCEDURAL,
    split_file: str = "",
) -> EpisodeView:
    """An SC-VLA dataset frame (as loaded by ``LeRobotDataset`` or as passed to ``add_frame``) as a view.

    Args:
        frame: the frame's features (torch tensors or numpy arrays, images CHW or HWC).
        title: the view's title.
        seed: the scenes' seed, to regenerate the affordance region (``None``: do not try).
        depth_unit: the unit the frame's depth is in (``m`` or ``mm``, LeRobot's default on load).
        affordance: an ``(H, W)`` affordance mask to show instead of regenerating one.
        heatmap: an optional ``(H, W)`` position-expert heat map.
        assets: the dataset's ``--assets`` (:func:`build_assets`), to regenerate the affordance region.
        split_file: the dataset's ``--split_file`` (:func:`build_split_file`).
    """
    front = to_hwc_uint8(frame[keys.FRONT])
    h, w = front.shape[:2]
    cam = CameraFrame(
        intrinsics=_vec(frame, keys.INTRINSICS).reshape(3, 3),
        extrinsics=_vec(frame, keys.EXTRINSICS).reshape(3, 4),
        width=w,
        height=h,
        front=front,
        depth=to_hw_depth(frame[keys.DEPTH], depth_unit) if keys.DEPTH in frame else None,
    )
    success = bool(_int(frame, keys.ATTEMPT_SUCCESS, 0)) if keys.ATTEMPT_SUCCESS in frame else None
    cause = FailureCause(_int(frame, keys.ATTEMPT_CAUSE, 0)).word if keys.ATTEMPT_CAUSE in frame else "none"
    disp = _vec(frame, keys.DISPLACEMENT)
    end = to_hwc_uint8(frame[keys.END_STATE]) if keys.END_STATE in frame else None
    attempt = AttemptView(
        index=0,
        pose=_vec(frame, keys.ATTEMPT_POSE).reshape(9),
        system="fast",
        success=success,
        cause=cause,
        displacement=None if disp is None else float(disp.reshape(-1)[0]),
        label="attempt",
        end_state=end,
    )
    reference = None
    action = _vec(frame, keys.ACTION)
    if action is not None and not np.allclose(action.reshape(9), attempt.pose, atol=1e-6):
        reference = AttemptView(
            index=1, pose=action.reshape(9), system="action", success=True, label="action (verified)"
        )
    candidates: list[Candidates] = []
    facts: dict[str, str] = {}
    source = CandidateSource(_int(frame, keys.CANDIDATE_SOURCE, 0)).name.lower()
    if keys.CANDIDATES in frame:
        poses = _vec(frame, keys.CANDIDATES).reshape(-1, 9)
        mask = _vec(frame, keys.CANDIDATE_MASK)
        keep = np.ones(len(poses), bool) if mask is None else mask.reshape(-1)[: len(poses)] > 0
        scores = _vec(frame, keys.CANDIDATE_SCORES, np.zeros(len(poses))).reshape(-1)[: len(poses)]
        if keep.any():
            candidates.append(Candidates(poses[keep], scores[keep], source))
    key = scene_key_of(frame, seed if seed is not None else 0)
    if key is not None:
        facts["scene"] = f"{key.category} / {key.split} / index {key.index}"
    for name, k in (("failure id", keys.FAILURE_ID), ("candidate index", keys.CANDIDATE_INDEX)):
        if k in frame:
            facts[name] = str(_int(frame, k, -1))
    facts["candidate source"] = source
    notes: list[str] = []
    if affordance is None and key is not None and seed is not None:
        affordance, why = regenerate_affordance(key, cam, assets=assets, split_file=split_file)
        notes.append(why)
    task = frame.get("task", "")
    return EpisodeView(
        kind="sample",
        title=title,
        task=task if isinstance(task, str) else str(task),
        camera=cam,
        attempts=[attempt],
        reference=reference,
        candidates=candidates,
        affordance=affordance,
        heatmap=None if heatmap is None else np.asarray(heatmap, dtype=np.float64),
        scene=key if key is not None and affordance is not None else None,
        facts=facts,
        notes=notes,
    )


# -------------------------------------------------------------------------------------------- logging
def log_sample(rec: rr.RecordingStream, view: EpisodeView) -> None:
    """Logs an SC-VLA sample view at the stream's current time (the caller sets ``frame_index``)."""
    entities.log_world(rec)
    cam = view.camera
    entities.log_camera(rec, cam)
    attempt = view.attempts[0]
    entities.log_end_state(rec, attempt.end_state)
    if view.affordance is not None:
        entities.log_affordance(rec, cam, view.affordance)
    if view.heatmap is not None:
        entities.log_heatmap(rec, cam, view.heatmap)
    for a in view.all_poses:
        name = paths.pose_name(None if a is view.reference else a.index)
        entities.log_pose_3d(rec, name, a, cam)
        entities.log_pose_2d(rec, paths.pose_2d(name), a, cam)
    entities.log_pose_2d(rec, paths.END_STATE_POSE, attempt, cam)
    entities.log_candidates(rec, view.candidates, cam)
    entities.log_summary(rec, view)
    entities.log_attempt_text(rec, attempt, view.task)
    entities.log_curves(rec, attempt)


def clear_absent(rec: rr.RecordingStream, previous: EpisodeView | None, view: EpisodeView) -> None:
    """Clears what the previous frame drew and this one lacks (latest-at would keep showing it)."""
    if previous is None:
        return
    stale: list[str] = []
    if previous.reference is not None and view.reference is None:
        stale += [paths.pose_3d(paths.pose_name(None)), paths.pose_2d(paths.pose_name(None))]
    if previous.candidates and not view.candidates:
        stale += [paths.CANDIDATES, paths.FRONT_CANDIDATES]
    if previous.affordance is not None and view.affordance is None:
        stale += [paths.AFFORDANCE_3D, paths.AFFORDANCE_2D]
    if previous.heatmap is not None and view.heatmap is None:
        stale.append(paths.HEATMAP)
    for path in stale:
        rec.log(path, rr.Clear(recursive=True))


def generic_keys(features: Mapping[str, Mapping[str, Any]]) -> tuple[list[str], list[str], list[str]]:
    """The ``(image, depth, vector)`` keys of a dataset's features, sorted as lerobot-dataset-viz does."""
    images, depths, vectors = [], [], []
    for key, ft in features.items():
        dtype, shape = ft.get("dtype"), tuple(ft.get("shape") or ())
        if dtype in ("image", "video"):
            is_depth = bool((ft.get("info") or {}).get("is_depth_map")) or (
                len(shape) == 3 and shape[-1] == 1 and "depth" in key
            )
            (depths if is_depth else images).append(key)
        elif key not in META_KEYS and dtype not in ("string",) and len(shape) == 1:
            vectors.append(key)
    return images, depths, vectors


def scalar_names(features: Mapping[str, Mapping[str, Any]], key: str) -> list[str]:
    """Per-dimension names of a vector feature (its flat ``names`` list, else ``<key>_<i>``)."""
    ft = features[key]
    dim = int(tuple(ft["shape"])[-1])
    names = ft.get("names")
    if isinstance(names, list) and len(names) == dim:
        return [str(n) for n in names]
    return [f"{key}_{i}" for i in range(dim)]


def log_generic_frame(
    rec: rr.RecordingStream,
    frame: Mapping[str, Any],
    features: Mapping[str, Mapping[str, Any]],
    *,
    skip: tuple[str, ...] = (),
    depth_unit: str = "m",
) -> None:
    """Every image, depth image and vector feature of a frame at its own key; the task at ``task``."""
    images, depths, vectors = generic_keys(features)
    for key in images:
        if key in frame and key not in skip:
            rec.log(key, rr.Image(to_hwc_uint8(frame[key])))
    for key in depths:
        if key in frame and key not in skip:
            rec.log(key, rr.DepthImage(to_hw_depth(frame[key], depth_unit), meter=1.0, colormap="viridis"))
    for key in vectors:
        if key in frame and key not in skip:
            rec.log(key, rr.Scalars(np.asarray(_numpy(frame[key]), dtype=np.float64).reshape(-1)))
    task = frame.get("task")
    if isinstance(task, str) and task:
        rec.log(paths.TASK, rr.TextDocument(task))


def log_generic_styles(rec: rr.RecordingStream, features: Mapping[str, Mapping[str, Any]]) -> None:
    """Series names of each vector feature (static), as lerobot-dataset-viz's blueprint overrides do."""
    for key in generic_keys(features)[2]:
        rec.log(key, rr.SeriesLines(names=scalar_names(features, key)), static=True)


def log_dataset_episode(
    rec: rr.RecordingStream,
    dataset: Any,
    *,
    seed: int | None = None,
    heatmaps: Mapping[int, NDArray[np.floating]] | None = None,
) -> EpisodeView | None:
    """Logs every frame of a loaded ``LeRobotDataset`` (load it with ``episodes=[k]`` for one episode).

    Frames go on the ``frame_index`` timeline (and ``timestamp``). SC-VLA samples are drawn in 3-D and any
    other dataset the way ``lerobot-dataset-viz`` draws it.

    Args:
        rec: the recording.
        dataset: a ``LeRobotDataset``.
        seed: the scenes' seed for the affordance region (default: ``meta/scvla_build.json``'s, else 0).
        heatmaps: optional ``(H, W)`` heat maps by the frame's global ``index``.

    Returns:
        The last frame's view for an SC-VLA dataset (for the PNG summary), else ``None``.
    """
    features = dataset.features
    scvla = is_scvla_features(features)
    unit = getattr(dataset, "depth_output_unit", "m") or "m"
    unit = "mm" if str(unit).lower() in ("mm", "millimeter", "millimetre") else "m"
    if seed is None:
        seed = build_seed(getattr(dataset, "root", None))
        seed = 0 if seed is None else seed
    assets = build_assets(getattr(dataset, "root", None))
    split_file = build_split_file(getattr(dataset, "root", None))
    log_generic_styles(rec, {k: v for k, v in features.items() if not (scvla and k in schema_keys())})
    if scvla:
        entities.log_curve_styles(rec)
    view: EpisodeView | None = None
    for i in range(len(dataset)):
        item = dataset[i]
        frame_index = _int(item, "frame_index", i)
        rec.set_time(paths.FRAME_TIMELINE, sequence=frame_index)
        if "timestamp" in item:
            rec.set_time("timestamp", duration=float(np.asarray(_numpy(item["timestamp"])).reshape(-1)[0]))
        if scvla:
            gidx = _int(item, "index", i)
            episode = _int(item, "episode_index", 0)
            previous = view
            view = sample_view(
                item,
                title=f"{dataset.repo_id} · episode {episode} · frame {frame_index}",
                seed=seed,
                depth_unit=unit,
                heatmap=None if heatmaps is None else heatmaps.get(gidx),
                assets=assets,
                split_file=split_file,
            )
            clear_absent(rec, previous, view)
            log_sample(rec, view)
        log_generic_frame(rec, item, features, skip=schema_keys() if scvla else (), depth_unit=unit)
    return view


def schema_keys() -> tuple[str, ...]:
    """The SC-VLA schema's feature keys (drawn in 3-D, not as generic images and curves)."""
    return tuple(schema.dataset_features(16))
