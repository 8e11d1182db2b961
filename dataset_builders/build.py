"""Orchestration of a build: jobs → shards → a worker pool → one merged LeRobotDataset.

:func:`build_dataset` is the entry point (the CLI and the main job call it):

1. If ``root`` already holds a finished build with the same generation parameters, it is returned as it is
   (an idempotent rerun); any other existing folder needs ``--overwrite=true``.
2. The manifest in the work folder (default ``<root>.build``) says which shards are finished; the others are
   built by ``num_workers`` processes (``spawn`` context; each creates its one SAPIEN render world with
   ``get_world(render=True, image_size=...)`` and keeps it for all its shards), or in this process when
   ``num_workers == 0``. A progress bar shows samples, their rate and the ETA.
3. The finished shards are merged, in shard order, with LeRobot's ``aggregate_datasets`` into a temporary
   folder, which gets the build record (``meta/scvla_build.json``) and the dataset card (``README.md``), and
   is renamed into place. The work folder is then removed (unless ``keep_shards``).
4. With ``push_to_hub`` the dataset is uploaded (:mod:`dataset_builders.hub`).

A kill at any moment loses at most the shards in flight: rerun the same command.
"""

from __future__ import annotations

import json
import logging
import multiprocessing as mp
import os
import queue
import shutil
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

from dataset_builders.config import BuildDatasetConfig
from dataset_builders.shards import Manifest, ShardRecord, build_shard, write_json_atomic
from lerobot_scvla.build_info import BUILD_INFO, read_build_info

logger = logging.getLogger(__name__)

# --------------------------------------------------------------------------------------------- workers
_WORKER: dict[str, Any] = {}


def make_world(cfg: BuildDatasetConfig) -> Any:
    """This process's render world, warmed up: the first render compiles shaders (seconds on lavapipe)."""
    from lerobot_scvla.scenes import SceneKey
    from lerobot_scvla.sim.world import get_world

    world = get_world(render=True, image_size=cfg.image_size)
    if not getattr(world, "_scvla_warm", False):
        key = SceneKey(cfg.build_categories[0], cfg.split, cfg.seed, 0)
        world.load(key, assets=cfg.assets, split_file=cfg.split_file)
        world.render()
        world._scvla_warm = True
    return world


def _init_worker(cfg: BuildDatasetConfig, progress: Any) -> None:
    """Worker initializer: one warmed-up render world per process, and the progress queue.

    It never raises (an initializer that raises breaks the whole pool with ``BrokenProcessPool``): a failed
    warm-up is kept and raised, with its message, by the worker's first shard.
    """
    logging.basicConfig(level=logging.WARNING)
    _WORKER["parent"] = os.getppid()
    _WORKER["progress"] = progress
    try:
        _WORKER["world"] = make_world(cfg)
    except Exception as exc:  # noqa: BLE001 - reported by _worker_build
        _WORKER["error"] = f"{type(exc).__name__}: {exc}"


def _worker_progress(n: int) -> None:
    """Reports a sample; exits when the main process is gone (a killed build leaves no busy orphans)."""
    if os.getppid() != _WORKER["parent"]:
        os._exit(1)
    _WORKER["progress"].put(n)


def _worker_build(cfg: BuildDatasetConfig, shard: int, work_dir: str) -> dict[str, Any]:
    if "world" not in _WORKER:
        raise RuntimeError(f"the worker's render world could not start: {_WORKER.get('error')}")
    record = build_shard(cfg, shard, Path(work_dir), _WORKER["world"], on_sample=_worker_progress)
    return record.to_dict()


def _make_bar(cfg: BuildDatasetConfig, total: int, initial: int) -> Any:
    from tqdm.auto import tqdm

    return tqdm(
        total=total,
        initial=initial,
        unit="sample",
        desc=f"scvla-build-dataset {cfg.repo_id}",
        disable=not cfg.progress,
        dynamic_ncols=True,
        smoothing=0.1,
    )


class _BarAndCallback:
    """The build's own bar plus a caller's ``on_sample`` callback, fed the same counts."""

    def __init__(self, bar: Any, on_sample: Callable[[int], None]) -> None:
        self.bar, self.on_sample = bar, on_sample

    def update(self, n: int = 1) -> None:
        self.bar.update(n)
        if n:
            self.on_sample(n)

    def close(self) -> None:
        self.bar.close()


def _run_shards(cfg: BuildDatasetConfig, manifest: Manifest, todo: list[int], bar: Any) -> None:
    """Builds ``todo`` shards, recording each in the manifest as soon as it is finished."""
    if not todo:
        return
    if cfg.num_workers == 0:
        world = make_world(cfg)
        for shard in todo:
            record = build_shard(cfg, shard, manifest.work_dir, world, on_sample=bar.update)
            manifest.mark_done(record)
        return
    ctx = mp.get_context("spawn")
    progress = ctx.Queue()
    workers = min(cfg.num_workers, len(todo))
    with ProcessPoolExecutor(
        workers, mp_context=ctx, initializer=_init_worker, initargs=(cfg, progress)
    ) as ex:
        pending: set[Future] = {ex.submit(_worker_build, cfg, s, str(manifest.work_dir)) for s in todo}
        try:
            while pending:
                done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                _drain(progress, bar)
                for fut in done:
                    manifest.mark_done(ShardRecord.from_dict(fut.result()))
            _drain(progress, bar)
        except BaseException:
            for fut in pending:
                fut.cancel()
            raise


def _drain(progress: Any, bar: Any) -> None:
    while True:
        try:
            bar.update(progress.get_nowait())
        except queue.Empty:
            return


# ------------------------------------------------------------------------------------------------ merge
def aggregate_into(repo_id: str, sources: list[Path], out: Path) -> Path:
    """LeRobot's ``aggregate_datasets`` of ``sources`` (in order) into ``out``, via ``out.tmp`` + rename."""
    import datasets
    from lerobot.datasets.aggregate import aggregate_datasets

    datasets.disable_progress_bars()
    tmp = out.with_name(out.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    aggregate_datasets(
        repo_ids=[f"{repo_id}-{r.name}" for r in sources],
        aggr_repo_id=repo_id,
        roots=sources,
        aggr_root=tmp,
        # One data file per source file: concatenating data files goes through pandas, which breaks on
        # Array2D columns (datasets' PandasArrayExtensionDtype bugs, huggingface/datasets#8375).
        concatenate_data=False,
    )
    _sort_stats(tmp)
    if out.exists():
        shutil.rmtree(out)
    os.replace(tmp, out)
    return out


def merge_groups(cfg: BuildDatasetConfig, num_shards: int) -> list[list[int]]:
    """The merge tree's first level: consecutive groups of ``cfg.merge_group`` shards (one group if few).

    A function of the shard count alone, so the result does not depend on how many workers merged it.
    """
    shards = list(range(num_shards))
    if num_shards <= cfg.merge_group:
        return [shards]
    return [shards[i : i + cfg.merge_group] for i in range(0, num_shards, cfg.merge_group)]


def merge_shards(cfg: BuildDatasetConfig, manifest: Manifest, root: Path) -> Path:
    """Merges the finished shards (in order) into ``root`` through a temporary folder and a rename.

    Up to ``merge_group`` shards are merged at once; more are merged in groups first (in parallel with
    ``num_workers`` processes; a finished group folder is kept for a rerun), then the groups are merged.
    """
    from dataset_builders.hub import write_dataset_card

    shards = sorted(manifest.shards)
    if shards != list(range(cfg.num_shards)):
        missing = sorted(set(range(cfg.num_shards)) - set(shards))
        raise RuntimeError(f"Cannot merge: shards {missing[:10]} are not finished.")
    groups = merge_groups(cfg, cfg.num_shards)
    if len(groups) == 1:
        sources = [manifest.shard_dir(s) for s in shards]
    else:
        group_dir = manifest.work_dir / "groups"
        group_dir.mkdir(parents=True, exist_ok=True)
        sources = [group_dir / f"group-{i:05d}" for i in range(len(groups))]
        jobs = [
            (cfg.repo_id, [manifest.shard_dir(s) for s in group], out)
            for group, out in zip(groups, sources, strict=True)
            if not (out / "meta" / "info.json").is_file()
        ]
        if cfg.num_workers > 1 and len(jobs) > 1:
            ctx = mp.get_context("spawn")
            with ProcessPoolExecutor(min(cfg.num_workers, len(jobs)), mp_context=ctx) as ex:
                for fut in [ex.submit(aggregate_into, *job) for job in jobs]:
                    fut.result()
        else:
            for job in jobs:
                aggregate_into(*job)
    merged = aggregate_into(cfg.repo_id, sources, manifest.work_dir / "merged")
    info = build_record(cfg, manifest)
    write_json_atomic(merged / BUILD_INFO, info)
    write_dataset_card(merged, cfg.repo_id, info, tags=cfg.tags)
    root.parent.mkdir(parents=True, exist_ok=True)
    old = None
    if root.exists():
        old = root.with_name(f".{root.name}.old.{os.getpid()}")
        os.replace(root, old)
    os.replace(merged, root)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return root


def _sort_stats(root: Path) -> None:
    """Rewrites ``meta/stats.json`` with sorted keys.

    ``aggregate_stats`` iterates over a set of feature names, so the key order follows the process's string
    hash seed; sorting makes two builds byte-identical (the values are the same either way).
    """
    from lerobot.datasets.io_utils import write_json

    path = root / "meta" / "stats.json"
    if path.is_file():
        stats = json.loads(path.read_text())
        write_json({k: dict(sorted(stats[k].items())) for k in sorted(stats)}, path)


def build_record(cfg: BuildDatasetConfig, manifest: Manifest) -> dict[str, Any]:
    """The deterministic build record stored in ``meta/scvla_build.json``."""
    from lerobot_scvla.schema import CandidateSource
    from lerobot_scvla.sim.sources import skipped_objects

    stats = manifest.total_stats()
    executed = stats.get("candidates_executed", 0)
    return {
        "generator": "dataset_builders (lerobot_scvla)",
        "params_hash": cfg.params_hash(),
        "params": cfg.generation_params(),
        "candidate_source": CandidateSource.PRIVILEGED_NOISE.name.lower(),
        "num_shards": cfg.num_shards,
        "stats": stats,
        "executed_candidate_success_rate": (stats.get("candidates_succeeded", 0) / executed)
        if executed
        else None,
        # PartNet-Mobility objects that could not be used (model id -> reason); they were skipped.
        "skipped_objects": skipped_objects(cfg.assets),
    }


# ------------------------------------------------------------------------------------------------ build
def build_dataset(cfg: BuildDatasetConfig, on_sample: Callable[[int], None] | None = None) -> Path:
    """Builds (or finishes building) the dataset ``cfg`` describes and returns its root.

    Deterministic for a given seed and shard count: the same flags give the same frames and metadata whatever
    ``num_workers`` is and however often the build was interrupted.

    Args:
        cfg: the build.
        on_sample: called with a count of samples built (or found finished: a resumed build's shards, a
            finished build's all), e.g. a caller's own progress bar (with ``progress=False``).

    Raises:
        FileExistsError: ``root`` holds something else and ``overwrite`` is false, or the work folder holds
            an unfinished build with other parameters.
        dataset_builders.hub.HubPushError: with ``push_to_hub``, when the upload failed (the local dataset is
            complete; the message says how to retry).
    """
    cfg.validate()
    root = cfg.dataset_root()
    work = cfg.build_dir()
    if root.exists():
        info = read_build_info(root)
        if info is not None and info.get("params_hash") == cfg.params_hash():
            logger.info("%s already holds this build; nothing to do.", root)
            if on_sample is not None:
                on_sample(cfg.num_samples)
            if not cfg.keep_shards:
                shutil.rmtree(work, ignore_errors=True)
            _maybe_push(cfg, root)
            return root
        if not cfg.overwrite:
            raise FileExistsError(
                f"{root} already exists and is not this build (other parameters, or not an SC-VLA build). "
                "Choose another --root / --repo_id, or pass --overwrite=true to replace it."
            )
    t0 = time.perf_counter()
    _report_skipped(cfg)
    manifest = Manifest.open(work, cfg.generation_params(), cfg.params_hash(), discard=cfg.overwrite)
    todo = [s for s in range(cfg.num_shards) if not manifest.is_done(s)]
    done_samples = sum(r.samples[1] - r.samples[0] for r in manifest.shards.values())
    if manifest.shards:
        logger.info("Resuming %s: %d of %d shards finished.", work, len(manifest.shards), cfg.num_shards)
    bar: Any = _make_bar(cfg, cfg.num_samples, done_samples)
    if on_sample is not None:
        if done_samples:
            on_sample(done_samples)
        bar = _BarAndCallback(bar, on_sample)
    try:
        _run_shards(cfg, manifest, todo, bar)
    finally:
        bar.close()
    merge_shards(cfg, manifest, root)
    if not cfg.keep_shards:
        shutil.rmtree(work, ignore_errors=True)
    logger.info("Built %s (%d samples) in %.1f s.", root, cfg.num_samples, time.perf_counter() - t0)
    _maybe_push(cfg, root)
    return root


def _report_skipped(cfg: BuildDatasetConfig) -> None:
    """Loads the build's objects here once (so the workers read them from the cache) and logs the skips."""
    from lerobot_scvla.sim.sources import skipped_objects

    cfg.build_categories  # noqa: B018 - loads every category's objects of the split, skipping unusable ones
    skipped = skipped_objects(cfg.assets)
    if skipped:
        logger.warning(
            "Skipping %d PartNet-Mobility object(s) that cannot be used: %s.",
            len(skipped),
            "; ".join(f"{k} ({v})" for k, v in skipped.items()),
        )


def _maybe_push(cfg: BuildDatasetConfig, root: Path) -> None:
    if cfg.push_to_hub:
        from dataset_builders.hub import push_dataset

        push_dataset(root, cfg.repo_id, private=cfg.private, tags=cfg.tags)
