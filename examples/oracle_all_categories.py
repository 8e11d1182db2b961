"""The scripted oracle on test scenes of every category (physics only; no render device needed).

For each category, loads test scenes ``0 .. N-1`` (``SceneKey(category, split, seed, i)``), executes one
oracle pose (contact on the affordance region, ``up`` = the inward normal) and reports the success rate, the
number of distinct shapes and the parts / joints / tasks seen; ``--markdown`` writes the table to a file.

Usage::

    python examples/oracle_all_categories.py --scenes 100
    python examples/oracle_all_categories.py --scenes 200 --markdown /tmp/oracle_table.md
    python examples/oracle_all_categories.py --categories Toilet,USB --scenes 50 --show-failures
    python examples/oracle_all_categories.py --scenes 0 --contact-sheet docs/images/categories.png  # Vulkan

``--contact-sheet`` renders test scene ``--sheet-scene`` of every category (RGB above depth, six per row) with
SAPIEN, which needs a render device (``source .venv/scvla-env.sh`` on a CPU machine).
"""

from __future__ import annotations

import argparse
import time
from collections import Counter

from lerobot_scvla.categories import ALL_CATEGORIES, is_seen
from lerobot_scvla.scenes import SceneKey
from lerobot_scvla.sim.objects import get_generator
from lerobot_scvla.sim.oracle import oracle_pose
from lerobot_scvla.sim.world import get_world


def run(categories: list[str], scenes: int, split: str, seed: int, show_failures: bool) -> list[dict]:
    """Per category: scenes, successes, tasks and joint kinds seen, failing scene indices."""
    world = get_world(render=False)
    rows = []
    for category in categories:
        t0 = time.perf_counter()
        wins, tasks, joints, failed = 0, Counter(), Counter(), []
        for i in range(scenes):
            spec = world.load(SceneKey(category, split, seed, i))
            result = world.execute(oracle_pose(spec))
            wins += result.success
            part = spec.target_part
            tasks[spec.task] += 1
            joints[part.joint.kind] += 1
            if not result.success:
                failed.append(i)
                if show_failures:
                    print(
                        f"    {category} scene {i}: shape {spec.obj.shape_id} {part.name}"
                        f" q0={spec.qpos[spec.target]:.3f} touched={result.touched_name}"
                        f" sealed={result.sealed} disp={result.displacement:.3f}"
                    )
        gen = get_generator(category)
        rows.append(
            {
                "category": category,
                "seen": is_seen(category),
                "scenes": scenes,
                "wins": wins,
                "rate": wins / scenes,
                "tasks": dict(tasks),
                "joints": dict(joints),
                "shapes": gen.num_shapes,
                "test_shapes": len(gen.shape_ids("test")),
                "failed": failed,
                "seconds": time.perf_counter() - t0,
            }
        )
        r = rows[-1]
        print(
            f"{category:<16} {'seen' if r['seen'] else 'unseen':<6} {r['rate']:7.1%}"
            f" of {scenes} {split} scenes"
            f"  ({r['seconds']:.1f} s)  tasks: {', '.join(sorted(tasks))}"
        )
    return rows


def joint_summary(category: str, shapes: int = 1000) -> dict:
    """Over all of a category's shapes: distinct shapes, and each task's joint kind and axis direction."""
    import hashlib

    gen = get_generator(category)
    digests, joints = set(), {}
    for shape_id in range(min(shapes, gen.num_shapes)):
        obj = gen.make(shape_id)
        digests.add(
            hashlib.sha256(repr((obj.base, [(p.shapes, p.joint) for p in obj.parts])).encode()).hexdigest()
        )
        for p in obj.parts:
            a = p.joint.axis
            k = int(max(range(3), key=lambda i: abs(a[i])))
            axis = "vertical" if k == 2 else "horizontal"
            word = "prismatic" if p.joint.kind == "prismatic" else "revolute"
            joints.setdefault(p.task, set()).add(f"{word}, {axis} ({'xyz'[k]})")
    return {"distinct": len(digests), "joints": {t: sorted(v) for t, v in joints.items()}}


def markdown(rows: list[dict], split: str, seed: int) -> str:
    """The oracle table in Markdown (with the joints and the distinct shapes of every category)."""
    out = [
        "| category | seen | task: joint, axis | distinct shapes (train / test) "
        f"| oracle success ({split}) |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        js = joint_summary(r["category"])
        joints = "<br>".join(f"{t}: {'; '.join(v)}" for t, v in sorted(js["joints"].items()))
        out.append(
            f"| {r['category']} | {'seen' if r['seen'] else 'unseen'} | {joints} | {js['distinct']} "
            f"({r['shapes'] - r['test_shapes']} / {r['test_shapes']}) | {r['rate']:.1%} of {r['scenes']} |"
        )
    return "\n".join(out) + "\n"


def render_sheet(
    categories: list[str], path: str, split: str, seed: int, index: int, size: int, per_row: int
) -> None:
    """One rendered scene per category as a grid of contact-sheet rows (RGB above depth), saved as PNG."""
    import numpy as np
    from PIL import Image

    from lerobot_scvla.render.contact_sheet import contact_sheet

    world = get_world(render=True, image_size=size)
    rows = []
    for start in range(0, len(categories), per_row):
        rgbs, depths, captions = [], [], []
        for category in categories[start : start + per_row]:
            spec = world.load(SceneKey(category, split, seed, index))
            view = world.render()
            rgbs.append(view.rgb)
            depths.append(view.depth)
            captions.append(f"{category}: {spec.task}")
        while len(rgbs) < per_row:  # pad the last row
            rgbs.append(np.full_like(rgbs[0], 255))
            depths.append(np.zeros_like(depths[0]))
            captions.append("")
        rows.append(contact_sheet(rgbs, depths, captions))
    Image.fromarray(np.concatenate(rows, axis=0)).save(path)
    print(f"wrote {path} ({len(categories)} categories)")


def main() -> None:
    """Parses the flags and prints the table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", type=int, default=100, help="test scenes per category")
    ap.add_argument("--split", default="test", choices=["train", "test", "test_b"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--categories", default="all", help="comma-separated categories, or all")
    ap.add_argument("--markdown", default="", help="write the table to this Markdown file")
    ap.add_argument("--show-failures", action="store_true")
    ap.add_argument("--contact-sheet", default="", help="render one scene per category into this PNG")
    ap.add_argument(
        "--sheet-scene", type=int, default=0, help="the scene index rendered for the contact sheet"
    )
    ap.add_argument("--sheet-size", type=int, default=224)
    args = ap.parse_args()
    cats = (
        list(ALL_CATEGORIES) if args.categories == "all" else [c.strip() for c in args.categories.split(",")]
    )
    if args.contact_sheet:
        render_sheet(cats, args.contact_sheet, args.split, args.seed, args.sheet_scene, args.sheet_size, 6)
    if args.scenes <= 0:
        return
    rows = run(cats, args.scenes, args.split, args.seed, args.show_failures)
    worst = min(rows, key=lambda r: r["rate"])
    print(
        f"lowest: {worst['category']} {worst['rate']:.1%};"
        f" mean {sum(r['rate'] for r in rows) / len(rows):.1%}"
    )
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(markdown(rows, args.split, args.seed))


if __name__ == "__main__":
    main()
