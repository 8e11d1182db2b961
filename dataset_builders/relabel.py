"""Relabel a built dataset's expert candidates with real expert outputs (``scvla-relabel-dataset``).

The builders store candidates from the privileged-plus-noise generator (``source = PRIVILEGED_NOISE``). Once
the experts exist, this command asks them instead, so that training and evaluation feedback come from the
same experts: for every failure (the frames sharing a ``failure_id``) it calls the expert with what a robot
has (images, depth, camera, the failed pose and its cause), verifies a correction for each of the best
``corrections_per_failure`` candidates by executing it in the simulator (the candidate itself, or the nearest
verified success around it, as the builder does), and writes a new dataset whose failure frames carry
``source = LEARNED``. Success frames are copied unchanged.

An expert is named by ``--experts``: one of the policy's experts (``depth``, ``repeat``, or ``learned``
with ``--expert_path=<position expert folder>``: ``lerobot_scvla.experts.factory``) or
``package.module:factory``, a callable returning a :data:`CandidateProvider`. Relabelling runs in one
process with a physics-only world (images come from the source dataset); it is much cheaper than a build,
since nothing is rendered.
"""

from __future__ import annotations

import importlib
import logging
import shutil
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla import keys, schema
from lerobot_scvla.categories import ALL_CATEGORIES
from lerobot_scvla.scenes import PROCEDURAL, SPLITS, SceneKey
from lerobot_scvla.schema import CandidateSource, FailureCause

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class FailureContext:
    """What an expert may see about one failure (never labels other than the diagnosed cause).

    Attributes:
        task: the plain task.
        front: ``(H, W, 3)`` uint8 view before the attempt.
        end_state: ``(H, W, 3)`` uint8 view after it.
        depth: ``(H, W)`` float32 depth in metres.
        intrinsics: ``(3, 3)``.
        extrinsics: ``(3, 4)`` world→camera.
        failed_pose: ``(9,)`` the failed pose (camera frame).
        cause: the diagnosed cause.
        scene_index: the scene index.
    """

    task: str
    front: NDArray[np.uint8]
    end_state: NDArray[np.uint8]
    depth: NDArray[np.float32]
    intrinsics: NDArray[np.float32]
    extrinsics: NDArray[np.float32]
    failed_pose: NDArray[np.float32]
    cause: FailureCause
    scene_index: int


CandidateProvider = Callable[[FailureContext, int], tuple[NDArray[np.floating], NDArray[np.floating]]]
"""``provider(context, n) -> (poses (m, 9), scores (m,))``, best first, ``m <= n``."""


def policy_expert_provider(name: str, expert_path: str = "") -> CandidateProvider:
    """A provider around one of the policy's experts (``lerobot_scvla.experts.factory``).

    ``expert_path`` is the ``learned`` experts' folder.
    """
    import torch

    from lerobot_scvla.experts.factory import ExpertsConfig, make_expert
    from lerobot_scvla.policy.slow_system import PoseNormalizer, SlowObservation

    expert = make_expert(ExpertsConfig(name=name, path=expert_path))

    def provide(ctx: FailureContext, n: int) -> tuple[NDArray[np.floating], NDArray[np.floating]]:
        images = {
            "front": torch.from_numpy(ctx.front).permute(2, 0, 1).float() / 255.0,
            "end_state": torch.from_numpy(ctx.end_state).permute(2, 0, 1).float() / 255.0,
        }
        obs = SlowObservation(
            task=ctx.task,
            images=images,
            executed_pose=ctx.failed_pose.astype(np.float64),
            normalizer=PoseNormalizer(np.ones(9), np.zeros(9)),
            depth=ctx.depth.astype(np.float64),
            intrinsics=ctx.intrinsics.astype(np.float64),
            extrinsics=ctx.extrinsics.astype(np.float64),
            attempt=1,
            scene_index=ctx.scene_index,
        )
        feedback = expert.propose(ctx.cause, obs, ctx.failed_pose.astype(np.float64), n)
        return feedback.poses, feedback.scores

    return provide


def resolve_provider(spec: str, expert_path: str = "") -> CandidateProvider:
    """The policy's experts (``depth``, ``repeat``, ``learned``) or ``package.module:factory`` (no args)."""
    if ":" in spec:
        module, _, attr = spec.partition(":")
        factory = getattr(importlib.import_module(module), attr)
        return factory()
    return policy_expert_provider(spec, expert_path)


@dataclass
class RelabelConfig:
    """``scvla-relabel-dataset``.

    Attributes:
        src_repo_id: the source dataset's id.
        src_root: the source dataset's folder.
        repo_id: the relabelled dataset's id.
        root: its folder (must not exist unless ``overwrite``).
        experts: ``depth`` | ``repeat`` | ``learned`` | ``package.module:factory``.
        expert_path: the ``learned`` experts' folder (from ``scvla-train-position-expert``).
        fold_expert_paths: cross-fitting (with ``experts=learned``, instead of ``expert_path``): the position
            experts of ``k = len(fold_expert_paths)`` folds, the ``i``-th trained without fold ``i``
            (``scvla-train-position-expert --dataset.folds=k --dataset.holdout_fold=i``). A failure is
            relabelled by the expert of its scene's fold (:func:`lerobot_scvla.experts.folds.scene_fold`),
            which never saw that object, so its candidates are as good as at test time, not better.
        corrections_per_failure: frames per failure (default: the source's).
        seed: the scene seed when the source frames lack ``scene.seed`` (default: the source build's, from
            ``meta/scvla_build.json``).
        assets: ``procedural`` or the PartNet-Mobility folder the source was built from (default: the
            source build's).
        fallback_tries: region contacts tried when a candidate fails, to verify a correction.
        overwrite: replace ``root``.
    """

    src_repo_id: str = "local/scvla_sapien"
    src_root: str | None = None
    repo_id: str = "local/scvla_sapien_relabelled"
    root: str | None = None
    experts: str = "depth"
    expert_path: str = ""
    fold_expert_paths: list[str] | None = None
    corrections_per_failure: int | None = None
    seed: int | None = None
    assets: str | None = None
    fallback_tries: int = 16
    overwrite: bool = False

    def __post_init__(self) -> None:
        if self.fold_expert_paths:
            if self.experts != "learned":
                raise ValueError(
                    f"--fold_expert_paths needs --experts=learned (got {self.experts!r}): the folds' experts "
                    "are learned position experts."
                )
            if self.expert_path:
                raise ValueError("Pass either --expert_path or --fold_expert_paths, not both.")
            if len(self.fold_expert_paths) < 2:
                raise ValueError(
                    f"--fold_expert_paths names {len(self.fold_expert_paths)} expert; cross-fitting needs "
                    "one per fold, at least 2."
                )


class FoldProviders:
    """One provider per cross-fitting fold; a scene is served by its fold's.

    Args:
        providers: the ``i``-th serves the scenes of fold ``i``.
        assets: the scenes' assets (the fold is a function of the object's shape).
        split_file: their split file.
    """

    def __init__(self, providers: list[CandidateProvider], assets: str, split_file: str = "") -> None:
        self.providers = providers
        self.assets = assets
        self.split_file = split_file
        self.failures_per_fold = [0] * len(providers)

    def for_scene(self, key: SceneKey) -> CandidateProvider:
        """The provider of ``key``'s fold (and counts the failure there)."""
        from lerobot_scvla.experts.folds import scene_fold

        fold = scene_fold(key, len(self.providers), self.assets, self.split_file)
        self.failures_per_fold[fold] += 1
        return self.providers[fold]


def _to_numpy_frame(item: dict[str, Any], features: dict[str, Any]) -> dict[str, Any]:
    """A decoded dataset item back to writeable frame values (uint8 HWC images, depth HW1, arrays)."""
    frame: dict[str, Any] = {}
    for key, ft in features.items():
        if key in ("timestamp", "frame_index", "episode_index", "index", "task_index"):
            continue
        value = item[key]
        if ft["dtype"] in ("image", "video"):
            arr = value.numpy().transpose(1, 2, 0)
            if key == keys.DEPTH:
                frame[key] = arr.astype(np.float32)
            else:
                frame[key] = np.round(arr * 255.0).clip(0, 255).astype(np.uint8)
        else:
            frame[key] = np.asarray(value.numpy()).reshape(tuple(ft["shape"]))
    frame["task"] = item["task"]
    return frame


def relabel_dataset(
    cfg: RelabelConfig,
    provider: CandidateProvider | None = None,
    on_frame: Callable[[int], None] | None = None,
) -> Path:
    """Writes the relabelled dataset and returns its root (see the module docstring).

    Args:
        cfg: the run.
        provider: ask this instead of ``cfg.experts`` (tests, custom experts).
        on_frame: called with ``1`` after each source frame (e.g. a progress bar's ``update``).
    """
    import datasets
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from dataset_builders.candidates import Candidates
    from dataset_builders.geometry import make_poses
    from dataset_builders.hub import write_dataset_card
    from dataset_builders.samples import verified_correction
    from dataset_builders.shards import write_json_atomic
    from lerobot_scvla.build_info import BUILD_INFO, read_build_info
    from lerobot_scvla.sim.world import get_world
    from lerobot_scvla.video_decoding import open_dataset, video_backend

    datasets.disable_progress_bars()
    if provider is not None and cfg.fold_expert_paths:
        raise ValueError("A provider was passed and --fold_expert_paths set: pass one of them.")
    src = open_dataset(cfg.src_repo_id, root=cfg.src_root, depth_output_unit="m")
    info = read_build_info(src.root) or {}
    params = info.get("params", {})
    seed = cfg.seed if cfg.seed is not None else params.get("seed")
    if seed is None and keys.SCENE_SEED not in src.meta.features:
        raise ValueError("The source has no build record: pass --seed (the scene seed it was built with).")
    assets = cfg.assets or params.get("assets") or PROCEDURAL
    split_file = params.get("split_file", "") if assets == params.get("assets") else ""
    k_frames = cfg.corrections_per_failure or params.get("corrections_per_failure") or 4
    folds = None
    if cfg.fold_expert_paths:
        folds = FoldProviders(
            [policy_expert_provider("learned", p) for p in cfg.fold_expert_paths], assets, split_file
        )
    elif provider is None:
        provider = resolve_provider(cfg.experts, cfg.expert_path)
    root = Path(cfg.root) if cfg.root else None
    if root is not None and root.exists():
        if not cfg.overwrite:
            raise FileExistsError(f"{root} exists; pass --overwrite=true to replace it.")
        shutil.rmtree(root)
    features = {
        k: v
        for k, v in src.meta.features.items()
        if k not in ("timestamp", "frame_index", "episode_index", "index", "task_index")
    }
    out = LeRobotDataset.create(
        cfg.repo_id,
        fps=src.meta.fps,
        features=features,
        root=root,
        robot_type=src.meta.robot_type,
        use_videos=False,
        video_backend=video_backend(),
    )
    world = get_world(render=False)
    cats = list(ALL_CATEGORIES)
    stats: Counter[str] = Counter()
    seen: set[int] = set()
    for i in range(len(src)):
        if on_frame is not None and i:
            on_frame(1)
        item = src[i]
        fid = int(item[keys.FAILURE_ID])
        if fid < 0:
            out.add_frame(_to_numpy_frame(item, features))
            out.save_episode()
            stats["successes"] += 1
            continue
        if fid in seen:
            continue
        seen.add(fid)
        frame = _to_numpy_frame(item, features)
        cause = FailureCause(int(frame[keys.ATTEMPT_CAUSE].reshape(-1)[0]))
        key = SceneKey(
            cats[int(frame[keys.SCENE_CATEGORY].reshape(-1)[0])],
            SPLITS[int(frame[keys.SCENE_SPLIT].reshape(-1)[0])],
            int(frame[keys.SCENE_SEED].reshape(-1)[0]) if keys.SCENE_SEED in frame else int(seed),
            int(frame[keys.SCENE_INDEX].reshape(-1)[0]),
        )
        spec = world.load(key, assets=assets, split_file=split_file)
        ctx = FailureContext(
            task=frame["task"],
            front=frame[keys.FRONT],
            end_state=frame[keys.END_STATE],
            depth=frame[keys.DEPTH][..., 0],
            intrinsics=frame[keys.INTRINSICS].reshape(3, 3),
            extrinsics=frame[keys.EXTRINSICS].reshape(3, 4),
            failed_pose=frame[keys.ATTEMPT_POSE].reshape(9).astype(np.float32),
            cause=cause,
            scene_index=key.index,
        )
        ask = folds.for_scene(key) if folds is not None else provider
        assert ask is not None
        poses, scores = ask(ctx, schema.MAX_CANDIDATES)
        poses = np.asarray(poses, dtype=np.float64).reshape(-1, 9)[: schema.MAX_CANDIDATES]
        scores = np.asarray(scores, dtype=np.float64).reshape(-1)[: len(poses)]
        if len(poses) == 0:
            stats["failures_dropped"] += 1
            continue
        rng = key.action_rng(f"relabel/failure{fid}")
        cand = Candidates(
            make_poses(poses[:, :3], poses[:, 3:6], poses[:, 6:9], rng),
            scores.astype(np.float32),
            CandidateSource.LEARNED,
        )
        padded, pscores, mask = cand.padded(schema.MAX_CANDIDATES)
        stats["failures"] += 1
        for k in range(min(k_frames, len(cand))):
            fb = key.action_rng(f"relabel/failure{fid}/correction{k}")
            action, executed = verified_correction(world, spec, cand.poses[k], fb, cfg.fallback_tries)
            stats["candidates_executed"] += 1
            stats["candidates_succeeded"] += int(executed == 1 and action is not None)
            if action is None:
                stats["corrections_unverified"] += 1
                continue
            new = dict(frame)
            new[keys.CANDIDATES] = padded.reshape(features[keys.CANDIDATES]["shape"])
            new[keys.CANDIDATE_SCORES] = pscores
            new[keys.CANDIDATE_MASK] = mask
            new[keys.CANDIDATE_SOURCE] = np.array([int(CandidateSource.LEARNED)], dtype=np.int64)
            new[keys.ACTION] = action.astype(np.float32)
            new[keys.CANDIDATE_INDEX] = np.array([k], dtype=np.int64)
            out.add_frame(new)
            out.save_episode()
    out.finalize()
    if on_frame is not None and len(src):
        on_frame(1)
    record = {
        **info,
        "relabelled_from": {"repo_id": cfg.src_repo_id, "root": str(src.root)},
        "candidate_source": "learned",
        "experts": cfg.experts,
        "relabel_stats": dict(sorted(stats.items())),
    }
    if folds is not None:
        record["cross_fit"] = {
            "folds": len(folds.providers),
            "fold_expert_paths": [str(p) for p in cfg.fold_expert_paths or []],
            "failures_per_fold": folds.failures_per_fold,
            "fold_of": "lerobot_scvla.experts.folds.scene_fold (category, shape id)",
        }
    elif cfg.expert_path:
        record["expert_path"] = str(cfg.expert_path)
    write_json_atomic(Path(out.root) / BUILD_INFO, record)
    write_dataset_card(out.root, cfg.repo_id, record)
    logger.info("Relabelled %s -> %s: %s", src.root, out.root, dict(stats))
    return Path(out.root)
