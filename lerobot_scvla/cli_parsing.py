"""Parsing a draccus config for a console script: bad flags end the process with one line, not a traceback."""

from __future__ import annotations

import sys

import draccus
from draccus.utils import ParsingError


def parse_or_exit[T](config_class: type[T], prog: str, argv: list[str] | None = None) -> T:
    """``draccus.parse`` of ``argv`` (default: the command line); bad input prints ``prog: <why>``, exits 2.

    draccus wraps a config's own ``ValueError`` (``--output_repo_id is required ...``) in a ``ParsingError``;
    the innermost message is the one printed.
    """
    try:
        return draccus.parse(config_class=config_class, args=sys.argv[1:] if argv is None else argv)
    except (ValueError, ParsingError) as exc:
        cause: BaseException = exc
        while isinstance(cause, ParsingError) and cause.__cause__ is not None:
            cause = cause.__cause__
        print(f"{prog}: {cause}", file=sys.stderr)
        sys.exit(2)
