"""Benchmark the experts on held-out test scenes, beside simple baselines from the same run.

For every scene (``--scenes`` per category of ``--task``, split ``--split``, rendered at ``--image_size``):

* **position**: the top-1 / top-5 hit rate on the target's affordance region (privileged labels, scoring
  only) of the position expert's contact points (also the reasoning expert's offline rule, whose default
  keeps their order), of the same points re-ranked by patch flatness (the offline rule with
  ``flat_weight=0.5``, an ablation), and of two baselines that see the same view: the centre of the
  object's depth blob (top-5: plus a cross of points around it) and uniformly random object pixels;
* **rotation**: at up to ``--contacts`` visible contact points drawn on the affordance region (so position
  errors do not leak in), the angle between the predicted up and the inward normal of the movable plane,
  for the rotation expert (PCA in the box), the normal of the nearest RANSAC plane, the central-difference
  normal at the pixel and the camera ray; and the rotation expert at the position expert's top-1 when it hits;
* **zero-shot pose** (a cross-check of the lerobot-eval "Experts" row): executing, once per scene, the
  experts' pose (position -> offline reasoning -> rotation) and the baseline pose (blob centre + nearest
  plane), success = the joint opens by more than 0.1.

Usage::

    source .venv/scvla-env.sh   # rendering on a CPU-only machine
    python examples/benchmark_experts.py --expert_path outputs/experts/position --task all --scenes 6
    python examples/benchmark_experts.py --expert_path outputs/experts/position --task Box --scenes 20

Prints a Markdown table and writes the numbers as JSON (``--out``).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections import defaultdict
from pathlib import Path

import numpy as np


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The 95 % Wilson interval of a rate ``k / n``."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def benchmark_scene(world, key, expert, flat_reasoning, rng, contacts: int) -> dict | None:
    """Every measurement of one scene, or ``None`` when the camera sees none of the affordance region."""
    from lerobot_scvla.experts.metrics import (
        NearestPlaneBaseline,
        angle_errors,
        blob_centre_pixels,
        camera_ray_up,
        pixel_normal_up,
        random_object_pixels,
    )
    from lerobot_scvla.experts.views import RGBDView
    from lerobot_scvla.pose import orthonormalize
    from lerobot_scvla.sim.labels import affordance_mask, sample_contacts_camera

    spec = world.load(key)
    obs = world.render()
    mask = affordance_mask(spec)
    if not mask.any():
        return None
    view = RGBDView.create(obs.rgb, obs.depth, obs.intrinsics, obs.extrinsics, spec.task)
    normal = spec.target_normal_camera()
    out: dict = {"category": key.category, "index": key.index}

    def hits(pixels) -> list[bool]:
        p = np.asarray(pixels, dtype=np.int64).reshape(-1, 2)
        return [bool(mask[v, u]) for u, v in p]

    t0 = time.perf_counter()
    points = expert.position.predict(view, max(5, expert.config.top_k))
    out["position_seconds"] = time.perf_counter() - t0
    flat = flat_reasoning.offline_ranking(view, points)
    out["hits"] = {
        "position expert (= offline reasoning rule)": hits(points.pixels[:5]),
        "re-ranked by flatness (flat_weight 0.5)": hits(points.pixels[flat][:5]),
        "blob centre": hits(blob_centre_pixels(view, 5)),
        "random object pixel": hits(random_object_pixels(view, 5, rng)),
    }
    # Rotation at visible region contacts (the position is right; only the rotation is scored).
    pts, _ = sample_contacts_camera(spec, rng, contacts)
    plane = NearestPlaneBaseline(view, rng)
    errs: dict[str, list[float]] = defaultdict(list)
    t0 = time.perf_counter()
    n_rot = 0
    for p in pts:
        u, v = view.pixel_of(p)
        if not view.valid[v, u] or abs(float(view.depth[v, u]) - float(p[2])) > 0.05 or not mask[v, u]:
            continue
        frame = expert.rotation.best(view, u, v)
        n_rot += 1
        ups = {
            "rotation expert (PCA box)": frame.up if frame is not None else camera_ray_up(view, u, v),
            "nearest plane (RANSAC)": plane.up(u, v),
            "pixel normal (central differences)": pixel_normal_up(view, u, v),
            "camera ray": camera_ray_up(view, u, v),
        }
        for name, up in ups.items():
            errs[name].append(float(angle_errors(up, normal)[0]))
    out["rotation_seconds"] = (time.perf_counter() - t0) / max(n_rot, 1)
    u, v = map(int, points.pixels[0])
    if mask[v, u]:
        frame = expert.rotation.best(view, u, v)
        if frame is not None:
            errs["rotation expert at position top-1 hits"].append(float(angle_errors(frame.up, normal)[0]))
    out["rotation_errors"] = dict(errs)
    # The zero-shot pose of the experts and of the baselines, executed once.
    fb = expert.zero_shot(view, 1)
    bu, bv = map(int, blob_centre_pixels(view, 1)[0])
    base_pose = orthonormalize(np.concatenate([view.points[bv, bu], plane.up(bu, bv), [1.0, 0.0, 0.0]]))
    out["success"] = {
        "experts (position -> offline reasoning -> rotation)": bool(world.execute(fb.poses[0]).success),
        "blob centre + nearest plane": bool(world.execute(base_pose).success),
    }
    return out


def summarize(rows: list[dict]) -> dict:
    """Hit rates, angle errors and success rates over ``rows``."""
    out: dict = {"scenes": len(rows)}
    if not rows:
        return out
    out["hit_rate"] = {}
    for name in rows[0]["hits"]:
        k1 = sum(r["hits"][name][0] for r in rows)
        k5 = sum(any(r["hits"][name][:5]) for r in rows)
        out["hit_rate"][name] = {
            "top1": k1 / len(rows),
            "top5": k5 / len(rows),
            "top1_ci": wilson(k1, len(rows)),
        }
    errs: dict[str, list[float]] = defaultdict(list)
    for r in rows:
        for name, vals in r["rotation_errors"].items():
            errs[name] += vals
    out["rotation_error_deg"] = {
        name: {
            "n": len(v),
            "mean": float(np.mean(v)),
            "median": float(np.median(v)),
            "within_30deg": float(np.mean(np.asarray(v) <= 30.0)),
        }
        for name, v in errs.items()
        if v
    }
    out["success_rate"] = {
        name: sum(r["success"][name] for r in rows) / len(rows) for name in rows[0]["success"]
    }
    out["seconds"] = {
        "position expert per scene": float(np.mean([r["position_seconds"] for r in rows])),
        "rotation expert per contact": float(np.mean([r["rotation_seconds"] for r in rows])),
    }
    return out


def markdown(summary: dict, title: str) -> str:
    """The summary as Markdown tables."""
    lines = [f"### {title} ({summary['scenes']} scenes)", "", "| position | top-1 | top-5 |", "|---|---|---|"]
    for name, r in summary.get("hit_rate", {}).items():
        lo, hi = r["top1_ci"]
        lines.append(f"| {name} | {r['top1']:.2f} [{lo:.2f}, {hi:.2f}] | {r['top5']:.2f} |")
    lines += [
        "",
        "| rotation (at region contacts) | contacts | mean ° | median ° | ≤ 30° |",
        "|---|---|---|---|---|",
    ]
    for name, r in summary.get("rotation_error_deg", {}).items():
        lines.append(f"| {name} | {r['n']} | {r['mean']:.1f} | {r['median']:.1f} | {r['within_30deg']:.2f} |")
    lines += ["", "| zero-shot pose, executed | success |", "|---|---|"]
    for name, rate in summary.get("success_rate", {}).items():
        lines.append(f"| {name} | {rate:.2f} |")
    return "\n".join(lines)


def main() -> None:
    """Runs the benchmark (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--expert_path", required=True, help="position expert checkpoint folder")
    parser.add_argument("--task", default="all", help="seen | unseen | all | a category (scene flags)")
    parser.add_argument("--split", default="test")
    parser.add_argument("--seed", type=int, default=0, help="the scenes' seed")
    parser.add_argument("--scenes", type=int, default=6, help="scenes per category")
    parser.add_argument("--contacts", type=int, default=3, help="region contacts per scene for rotation")
    parser.add_argument("--image_size", type=int, default=128)
    parser.add_argument("--out", default="outputs/benchmarks/experts.json")
    args = parser.parse_args()

    from lerobot_scvla.categories import SEEN_CATEGORIES, resolve_task
    from lerobot_scvla.experts.learned import LearnedExpert
    from lerobot_scvla.experts.reasoning import ReasoningExpert, ReasoningExpertConfig
    from lerobot_scvla.scenes import SceneKey
    from lerobot_scvla.sim.objects import PROCEDURAL_CATEGORIES
    from lerobot_scvla.sim.world import get_world

    expert = LearnedExpert.from_path(args.expert_path)
    flat_reasoning = ReasoningExpert(ReasoningExpertConfig(flat_weight=0.5), expert.rotation)
    world = get_world(render=True, image_size=args.image_size)
    cats = [c for c in resolve_task(args.task) if c in PROCEDURAL_CATEGORIES]
    rows: list[dict] = []
    skipped = 0
    start = time.perf_counter()
    for c in cats:
        rng = np.random.default_rng([args.seed, len(c), sum(map(ord, c))])
        for i in range(args.scenes):
            key = SceneKey(c, args.split, args.seed, i)
            row = benchmark_scene(world, key, expert, flat_reasoning, rng, args.contacts)
            if row is None:
                skipped += 1
            else:
                rows.append(row)
    groups = {
        "seen": [r for r in rows if r["category"] in SEEN_CATEGORIES],
        "unseen": [r for r in rows if r["category"] not in SEEN_CATEGORIES],
    }
    result = {
        "args": vars(args),
        "skipped_scenes_without_visible_region": skipped,
        "seconds": time.perf_counter() - start,
        "summary": {k: summarize(v) for k, v in groups.items() if v},
        "per_category": {c: summarize([r for r in rows if r["category"] == c]) for c in cats},
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2))
    for name, summary in result["summary"].items():
        print(markdown(summary, f"{name} categories, split {args.split}"), end="\n\n")
    print(
        f"{len(rows)} scenes ({skipped} without a visible region skipped) "
        f"in {result['seconds']:.0f} s -> {out}"
    )


if __name__ == "__main__":
    main()
