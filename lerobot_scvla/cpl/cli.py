"""``scvla-cpl``: continuous policy learning from the command line (draccus flags, ``docs/cpl.md``)."""

from __future__ import annotations

import logging
import sys

import draccus

from lerobot_scvla.cpl.configuration_cpl import CPLConfig


def main(argv: list[str] | None = None) -> int:
    """Parses the flags and runs (or resumes) CPL; prints the per-round table."""
    cfg = draccus.parse(config_class=CPLConfig, args=sys.argv[1:] if argv is None else argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    from lerobot_scvla.cpl.loop import run_cpl

    try:
        cfg.validate_paths()
    except ValueError as exc:
        print(f"scvla-cpl: {exc}", file=sys.stderr)
        return 2
    run_cpl(cfg)
    return 0


if __name__ == "__main__":
    sys.exit(main())
