r"""The scripted oracle on each PartNet-Mobility object of a folder, one object at a time (docs/partnet.md).

For every object of a benchmark category that loads, a folder holding only a symlink to it is made (so scene
``i`` always draws that object), and the oracle pose (a contact on the affordance region, ``up`` the inward
normal) is executed once in each of the ``test`` scenes ``0 .. scenes-1``. Objects that do not load, or whose
category is not a benchmark one, are listed with the reason. Physics only: no Vulkan device is needed.

Example (the development objects)::

    python examples/oracle_partnet_objects.py ../shared/partnet_dev --scenes 20 \
        --output_json docs/results/partnet_dev_oracle.json
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

from lerobot_scvla.categories import ALL_CATEGORIES
from lerobot_scvla.results_file import provenance
from lerobot_scvla.sim.oracle import oracle_success
from lerobot_scvla.sim.partnet import PartNetError, PartNetWarning, load_partnet_object
from lerobot_scvla.sim.world import get_world


def object_folders(root: Path) -> list[Path]:
    """The object folders of ``root`` (those holding a ``mobility.urdf``), by model id."""
    return sorted((p for p in root.iterdir() if (p / "mobility.urdf").is_file()), key=lambda p: p.name)


def oracle_on_object(folder: Path, scenes: int, seed: int = 0) -> dict[str, Any]:
    """The oracle's wins on ``scenes`` test scenes of a folder holding only ``folder``'s object."""
    category = json.loads((folder / "meta.json").read_text()).get("model_cat", "?")
    if category not in ALL_CATEGORIES:  # map it with --category_map / its env var to include it
        return {"model_id": folder.name, "category": category, "status": "not a benchmark category"}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PartNetWarning)
            obj = load_partnet_object(folder)
    except PartNetError as exc:
        return {"model_id": folder.name, "category": category, "status": "rejected", "reason": str(exc)}
    world = get_world(render=False)
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / folder.name).symlink_to(folder.resolve())
        per_category = oracle_success(world, [obj.category], scenes, "test", seed, assets=tmp)
    wins = round(per_category[obj.category][1] * scenes)
    return {
        "model_id": folder.name,
        "category": obj.category,
        "status": "usable",
        "wins": wins,
        "scenes": scenes,
    }


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Runs the oracle on every object of the folder, prints a line per object, writes the JSON if asked."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folder", type=Path, help="a folder of PartNet-Mobility objects")
    parser.add_argument("--scenes", type=int, default=20, help="test scenes per object")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--output_json", type=Path, default=None)
    args = parser.parse_args(argv)
    start = time.time()
    rows = [oracle_on_object(f, args.scenes, args.seed) for f in object_folders(args.folder)]
    for r in rows:
        figure = f"{r['wins']}/{r['scenes']}" if "wins" in r else r.get("reason", "")
        print(f"{r['model_id']:>8}  {r.get('category', '?'):<18} {r['status']:<26} {figure}")
    usable = [r for r in rows if "wins" in r]
    print(
        f"{len(usable)} usable objects; the oracle opened {sum(r['wins'] for r in usable)} of "
        f"{sum(r['scenes'] for r in usable)} scenes ({time.time() - start:.0f} s)"
    )
    out = {"kind": "scvla_partnet_oracle", "folder": str(args.folder), "seed": args.seed, "objects": rows}
    out.update(provenance())
    if args.output_json:
        args.output_json.write_text(json.dumps(out, indent=2) + "\n")
    return out


if __name__ == "__main__":
    main()
