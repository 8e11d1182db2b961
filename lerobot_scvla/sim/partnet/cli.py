"""``scvla-partnet-index <folder>``: which PartNet-Mobility objects of a folder are usable, and why not.

Prints per category usable / total, each object's kept targets and load time, and the reason for each
rejected object (``--verbose``: for each dropped movable link too). The index is cached in the user cache
folder; objects of categories outside the benchmark are reported as such, ``--category_map Oven=Microwave``
maps them onto a benchmark category.
"""

from __future__ import annotations

import argparse
import sys

from lerobot_scvla.sim.partnet.catalog import build_catalog, format_catalog
from lerobot_scvla.sim.partnet.errors import PartNetError
from lerobot_scvla.sim.partnet.urdf import default_category_map, parse_category_map


def main(argv: list[str] | None = None) -> int:
    """The console command; returns the exit status (1 when the folder has no object, 2 for a bad flag)."""
    parser = argparse.ArgumentParser(prog="scvla-partnet-index", description=__doc__.splitlines()[0])
    parser.add_argument("folder", help="a folder of PartNet-Mobility objects (or one object's folder)")
    parser.add_argument(
        "--category_map",
        default=None,
        help="PartNet categories mapped onto benchmark ones, e.g. Oven=Microwave,CoffeeMachine=Microwave "
        "(default: $LEROBOT_SCVLA_PARTNET_CATEGORY_MAP)",
    )
    parser.add_argument(
        "--verbose", action="store_true", help="list each dropped movable link and its reason"
    )
    parser.add_argument("--no_progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    try:
        cmap = default_category_map() if args.category_map is None else parse_category_map(args.category_map)
    except PartNetError as exc:
        print(f"scvla-partnet-index: {exc}", file=sys.stderr)
        return 2
    import warnings

    from lerobot_scvla.sim.partnet.errors import PartNetWarning

    warnings.simplefilter("ignore", PartNetWarning)  # the index lists every reason itself
    try:
        entries = build_catalog(args.folder, cmap, progress=not args.no_progress)
    except PartNetError as exc:
        print(f"scvla-partnet-index: {exc}", file=sys.stderr)
        return 1
    if not entries:
        print(
            f"scvla-partnet-index: {args.folder} holds no PartNet-Mobility object (mobility.urdf).",
            file=sys.stderr,
        )
        return 1
    print(format_catalog(entries, args.verbose))
    usable = sum(e.status == "usable" for e in entries)
    print(f"total: {usable} / {len(entries)} usable")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
