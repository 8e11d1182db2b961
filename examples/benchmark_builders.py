"""Benchmark the dataset builders: samples per minute per core, the 2-worker speed-up, the env's attempt rate.

In one run it prints:

* the env's own attempt rate (``SapienArticulatedEnv``: ``reset`` + ``step`` with the oracle pose, and
  ``step`` alone), at the same image size, in this process;
* a build of ``--samples`` samples (the paper's mix: 12 successes per 15 failures, ``--corrections``
  corrections each) with 1 worker and with 2 workers: end-to-end wall time (process start-up, shader
  compilation and the merge included) and the steady-state rate over the shards (first shard start to last
  shard end), as samples per minute per core, with the speed-up of 2 workers over 1;
* where a sample's time goes (making it in the simulator vs. LeRobot's ``save_episode``), attempts per sample;
* the raw success fraction of the privileged-plus-noise candidates (every candidate of ``--calib`` failures
  executed), per cause, and that of the candidates the builder executes (the best ``--corrections``);
* the extrapolation to the paper's 12k successes + 15k failures on 16 cores.

Usage::

    source .venv/scvla-env.sh   # rendering on a CPU-only machine
    python examples/benchmark_builders.py                      # ~5 min on 2 cores
    python examples/benchmark_builders.py --samples 40 --image_size 64
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import shutil
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np


def env_attempt_rate(image_size: int, scenes: int) -> dict[str, float]:
    """Attempts per second of the env itself (one process, render world), reset + step and step alone."""
    from lerobot_scvla.envs.sapien_env import SapienArticulatedEnv
    from lerobot_scvla.sim.objects import PROCEDURAL_CATEGORIES
    from lerobot_scvla.sim.oracle import oracle_pose

    envs = {
        c: SapienArticulatedEnv(c, split="train", image_size=image_size, max_attempts=100)
        for c in PROCEDURAL_CATEGORIES
    }
    envs[PROCEDURAL_CATEGORIES[0]].reset(seed=10_000)  # warm-up: the first render compiles shaders
    t_episode, t_step, steps = 0.0, 0.0, 0
    for i in range(scenes):
        env = envs[PROCEDURAL_CATEGORIES[i % len(PROCEDURAL_CATEGORIES)]]
        t0 = time.perf_counter()
        env.reset(seed=i)
        pose = oracle_pose(env.scene_spec)
        env.step(pose)
        t_episode += time.perf_counter() - t0
        t0 = time.perf_counter()
        for _ in range(3):
            env.step(pose)
        t_step += time.perf_counter() - t0
        steps += 3
    return {"reset_and_step_per_s": scenes / t_episode, "step_per_s": steps / t_step}


def timed_build(cfg) -> dict[str, float]:
    """Builds ``cfg`` (keeping its shards) and returns wall time, steady-state span and the shard records."""
    from dataset_builders.build import build_dataset

    t0 = time.perf_counter()
    build_dataset(cfg)
    wall = time.perf_counter() - t0
    manifest = json.loads((cfg.build_dir() / "manifest.json").read_text())
    shards = manifest["shards"]
    span = max(s["finished_at"] for s in shards) - min(s["started_at"] for s in shards)
    from dataset_builders.build import merge_shards
    from dataset_builders.shards import Manifest

    man = Manifest.open(cfg.build_dir(), cfg.generation_params(), cfg.params_hash())
    t0 = time.perf_counter()
    merge_shards(cfg, man, cfg.build_dir() / "merge_again")
    merge = time.perf_counter() - t0
    stats = defaultdict(int)
    for s in shards:
        for k, v in s["stats"].items():
            stats[k] += v
    return {
        "wall": wall,
        "span": span,
        "shard_seconds": sum(s["seconds"] for s in shards),
        "sim_seconds": sum(s["sim_seconds"] for s in shards),
        "cpu_seconds": sum(s["cpu_seconds"] for s in shards),
        "episodes": sum(s["episodes"] for s in shards),
        "merge": merge,
        "shards": len(shards),
        "stats": dict(stats),
    }


def candidate_success(image_size: int, failures: int, corrections: int) -> dict[str, float]:
    """Executes every candidate of ``failures`` failures: the raw success fraction, per cause."""
    from dataset_builders.candidates import privileged_candidates
    from dataset_builders.config import BuildDatasetConfig
    from dataset_builders.jobs import plan_job
    from dataset_builders.samples import execute, failure_attempt
    from lerobot_scvla.sim.world import get_world

    cfg = BuildDatasetConfig(num_success=0, num_failure=failures, image_size=image_size, seed=12345)
    world = get_world(render=True, image_size=image_size)
    per_cause: dict[str, list[bool]] = defaultdict(list)
    top: list[bool] = []
    for g in range(failures):
        job = plan_job(cfg, g)
        spec = world.load(job.scene_key())
        front = world.render()
        for t in range(cfg.sampling.max_tries):
            kept = failure_attempt(world, spec, front, job, 0, t, cfg)
            if kept is not None:
                break
        else:
            continue
        pose, _, cause = kept
        cands = privileged_candidates(spec, pose, cause, spec.key.action_rng(f"bench/{g}"), cfg.candidates)
        ok = [execute(world, p).success for p in cands.poses]
        per_cause[cause.word] += ok
        top += ok[:corrections]
    out = {k: float(np.mean(v)) for k, v in sorted(per_cause.items())}
    out["all"] = float(np.mean([x for v in per_cause.values() for x in v]))
    out[f"best_{corrections}"] = float(np.mean(top))
    return out


def main() -> None:
    """Runs the benchmark (see the module docstring)."""
    from dataset_builders.config import BuildDatasetConfig

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--samples", type=int, default=54, help="samples per build (12:15 successes:failures)"
    )
    parser.add_argument("--corrections", type=int, default=4, help="corrections per failure (paper: ~4)")
    parser.add_argument("--image_size", type=int, default=128)
    parser.add_argument("--shard_size", type=int, default=6)
    parser.add_argument("--env_scenes", type=int, default=30)
    parser.add_argument("--calib", type=int, default=60, help="failures whose candidates are all executed")
    parser.add_argument("--workdir", default=None)
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    work = Path(args.workdir or tempfile.mkdtemp(prefix="scvla_bench_"))
    cores = os.cpu_count() or 1
    n_success = round(args.samples * 12 / 27)
    n_failure = args.samples - n_success
    print(
        f"machine: {cores} cores; image {args.image_size}px; {args.samples} samples per build "
        f"({n_success} successes + {n_failure} failures x {args.corrections} corrections)"
    )

    env = env_attempt_rate(args.image_size, args.env_scenes)
    print(
        f"env attempt rate (1 process): {env['step_per_s']:.1f} steps/s, "
        f"{env['reset_and_step_per_s']:.1f} (reset + step)/s "
        f"= {60 * env['step_per_s']:.0f} attempts/min/core"
    )

    results = {}
    for workers in (1, 2):
        root = work / f"w{workers}"
        shutil.rmtree(root, ignore_errors=True)
        shutil.rmtree(root.with_name(root.name + ".build"), ignore_errors=True)
        cfg = BuildDatasetConfig(
            repo_id=f"local/bench_w{workers}",
            root=str(root),
            num_success=n_success,
            num_failure=n_failure,
            corrections_per_failure=args.corrections,
            image_size=args.image_size,
            shard_size=args.shard_size,
            num_workers=workers,
            keep_shards=True,
            progress=False,
        )
        load = os.getloadavg()[0]
        r = timed_build(cfg)
        results[workers] = r
        print(
            f"{workers} worker(s): wall {r['wall']:.1f} s end to end "
            f"({60 * args.samples / r['wall']:.0f} samples/min, start-up and merge included); "
            f"steady state {60 * args.samples / r['span']:.0f} samples/min; per core "
            f"{60 * args.samples / r['shard_seconds']:.0f} samples/min of wall time, "
            f"{60 * args.samples / r['cpu_seconds']:.0f} per CPU-minute (load average before: {load:.1f})"
        )
    one, two = results[1], results[2]
    speedup_steady = one["span"] / two["span"]
    speedup_wall = one["wall"] / two["wall"]
    print(
        f"2-worker speed-up: {speedup_steady:.2f}x steady state, {speedup_wall:.2f}x end to end "
        f"(on {cores} cores; load average now {os.getloadavg()[0]:.1f})"
    )
    st = one["stats"]
    attempts = st.get("attempts", 0) / args.samples
    sim_share = one["sim_seconds"] / one["shard_seconds"]
    print(
        f"per sample: {attempts:.1f} attempts executed; time {100 * sim_share:.0f}% simulator, "
        f"{100 * (1 - sim_share):.0f}% LeRobot writing ({one['episodes']} episodes); "
        f"executed candidates that succeeded: "
        f"{st.get('candidates_succeeded', 0) / max(1, st.get('candidates_executed', 0)):.2f}"
    )
    print(
        f"merge (aggregate_datasets, one process): {one['merge']:.1f} s for {one['shards']} shards "
        f"({one['episodes']} episodes) = {one['merge'] / one['shards']:.2f} s per shard"
    )
    print(
        f"builder's own attempt rate: {st.get('attempts', 0) / one['sim_seconds']:.1f} attempts/s inside "
        f"sample making (env: {env['step_per_s']:.1f} steps/s)"
    )

    cand = candidate_success(args.image_size, args.calib, args.corrections)
    print(
        "raw candidate success (every candidate executed): "
        + ", ".join(f"{k} {v:.2f}" for k, v in cand.items())
    )

    per_core = 60 * args.samples / one["cpu_seconds"]  # samples per CPU-minute, steady state
    paper = 12_000 + 15_000
    efficiency = max(0.05, min(1.0, speedup_steady / 2.0))
    ideal = paper / (per_core * 16)
    print(
        f"extrapolation: 12k + 15k samples (x{args.corrections} corrections) on 16 cores at {per_core:.0f} "
        f"samples/min/core: ~{ideal:.0f} min at full efficiency, ~{ideal / efficiency:.0f} min at the "
        f"{100 * efficiency:.0f}% 2-worker efficiency measured here; + ~30 s start-up and the merge "
        f"(see docs/datasets.md)"
    )


if __name__ == "__main__":
    main()
