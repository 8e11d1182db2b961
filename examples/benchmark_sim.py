"""Benchmark the SAPIEN world: attempts per second per core, SAPIEN's own cost, and the oracle's success.

Prints, in one run on one core (the process is pinned to a single CPU unless ``--all-cores``):

* SAPIEN's own cost: one ``scene.step()`` during the pulls themselves (timed inside ``execute``), and one
  RGB-D render (``update_render`` + ``take_picture`` + Color/Position/Segmentation); the ceiling is one pull's
  worth of steps
  (``pull_time / timestep``), plus one render for the rendered attempt;
* our attempts per second (restore + execute a pose, and the same plus rendering the end state), beside that
  ceiling;
* the cost of loading a new scene;
* the scripted oracle's success rate per category over ``--scenes`` test scenes (physics-only, so it also runs
  without a render device).

Usage::

    python examples/benchmark_sim.py --scenes 100
    python examples/benchmark_sim.py --scenes 20 --no-render     # no Vulkan device needed

Rendering needs Vulkan: on a CPU-only machine run ``eval "$(scripts/setup_vulkan.sh)"`` first.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from lerobot_scvla.scenes import SceneKey
from lerobot_scvla.sim.objects import PROCEDURAL_CATEGORIES
from lerobot_scvla.sim.oracle import oracle_pose, oracle_success


def _sapien_render(world) -> None:
    """SAPIEN's own render of the camera: what :meth:`SapienWorld.render` adds its conversions to."""
    cam = world.camera
    world.scene.update_render()
    cam.take_picture()
    for name in ("Color", "Position", "Segmentation"):
        cam.get_picture(name)


def measure_costs(
    world, categories: list[str], scenes: int, render: bool, repeat: int = 5
) -> dict[str, float]:
    """Mean SAPIEN step / render cost and our attempt cost over a few scenes of each category."""
    step_s, render_s, attempt_s, attempt_r_s, load_s = [], [], [], [], []
    for category in categories:
        for i in range(scenes):
            t0 = time.perf_counter()
            spec = world.load(SceneKey(category, "test", 0, i))
            load_s.append(time.perf_counter() - t0)
            pose = oracle_pose(spec)
            world.execute(pose)  # warm-up
            pulls = []
            t0 = time.perf_counter()
            for _ in range(repeat):
                world.restore()
                pulls.append(world.execute(pose))
            attempt_s.append((time.perf_counter() - t0) / repeat)
            # SAPIEN's own step cost, timed inside the same pulls.
            step_s.append(sum(r.step_seconds for r in pulls) / max(1, sum(r.steps for r in pulls)))
            if render:
                world.restore()
                _sapien_render(world)
                t0 = time.perf_counter()
                for _ in range(2 * repeat):
                    _sapien_render(world)
                render_s.append((time.perf_counter() - t0) / (2 * repeat))
                t0 = time.perf_counter()
                for _ in range(repeat):
                    world.restore()
                    world.execute(pose, render_end_state=True)
                attempt_r_s.append((time.perf_counter() - t0) / repeat)
    out = {
        "step": float(np.mean(step_s)),
        "attempt": float(np.mean(attempt_s)),
        "load": float(np.mean(load_s)),
    }
    if render:
        out["render"] = float(np.mean(render_s))
        out["attempt_rendered"] = float(np.mean(attempt_r_s))
    return out


def main(argv: list[str] | None = None) -> None:
    """Runs the benchmark and prints its figures."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", type=int, default=100, help="test scenes per category for the oracle")
    parser.add_argument("--timing-scenes", type=int, default=3, help="scenes per category for the timings")
    parser.add_argument("--categories", default=",".join(PROCEDURAL_CATEGORIES))
    parser.add_argument("--split", default="test", choices=["train", "test", "test_b"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--image-size", type=int, default=224)
    parser.add_argument("--no-render", action="store_true", help="physics only (no Vulkan device needed)")
    parser.add_argument("--all-cores", action="store_true", help="do not pin the process to one CPU")
    args = parser.parse_args(argv)
    categories = [c.strip() for c in args.categories.split(",") if c.strip()]

    if not args.all_cores and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()

    from lerobot_scvla.sim.world import SapienWorld

    render = not args.no_render
    t0 = time.perf_counter()
    world = SapienWorld(render=render, image_size=args.image_size)
    if render:
        world.load(SceneKey(categories[0], "test", 0, 0))
        world.render()  # the first render compiles shaders
    print(f"world ready in {time.perf_counter() - t0:.1f} s (render={render}, {cores} core(s))")
    if render:
        import sapien

        print("device:", sapien.render.get_device_summary().strip().splitlines()[0])

    costs = measure_costs(world, categories, args.timing_scenes, render)
    steps = round(world.suction.pull_time / world.suction.timestep)
    ceiling = 1.0 / (steps * costs["step"])
    size = f"{args.image_size}x{args.image_size}"
    rate = 1.0 / costs["step"]
    step_us = costs["step"] * 1e6
    print(f"\nSAPIEN step during a pull: {step_us:.1f} us ({rate:.0f} steps/s); a pull = {steps} steps")
    print(f"scene load (rebuild the articulation): {costs['load'] * 1e3:.2f} ms")
    unit = "attempts/s/core" if cores == 1 else f"attempts/s (one process on {cores} cores)"
    per_core = 1.0 / costs["attempt"]
    print(
        f"{unit}, no render: {per_core:.1f}  (SAPIEN ceiling {ceiling:.1f}, {per_core / ceiling:.0%} of it; "
        f"{costs['attempt'] * 1e3:.2f} ms each)"
    )
    if render:
        ceiling_r = 1.0 / (steps * costs["step"] + costs["render"])
        per_core_r = 1.0 / costs["attempt_rendered"]
        print(f"SAPIEN {size} RGB-D render: {costs['render'] * 1e3:.2f} ms")
        print(
            f"{unit}, with a {size} RGB-D end-state render: {per_core_r:.1f}  "
            f"(SAPIEN ceiling {ceiling_r:.1f}, {per_core_r / ceiling_r:.0%} of it; "
            f"{costs['attempt_rendered'] * 1e3:.2f} ms each)"
        )

    t0 = time.perf_counter()
    physics = world if not render else SapienWorld(render=False)
    results = oracle_success(physics, categories, args.scenes, args.split, args.seed)
    print(f"\noracle success on {args.split} scenes (seed {args.seed}), {time.perf_counter() - t0:.1f} s:")
    for category, (n, rate) in results.items():
        print(f"  {category:18s} {rate:6.1%}  ({n} scenes)")
    rates = [r for _, r in results.values()]
    print(f"  {'mean':18s} {np.mean(rates):6.1%}   min {min(rates):.1%}")


if __name__ == "__main__":
    main()
