"""The build record a dataset builder leaves in a finished dataset (``meta/scvla_build.json``).

:mod:`dataset_builders.build` writes it (generation parameters, their hash and the sample counters); the
library reads it back (e.g. the position expert's data loader, for the scene seed to regenerate the scenes
from) without importing the builders.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

BUILD_INFO = "meta/scvla_build.json"
"""The build record inside a finished dataset: generation parameters, their hash and the sample counters."""


def read_build_info(root: Path | str) -> dict[str, Any] | None:
    """The build record of a finished dataset, or ``None`` if ``root`` is not one of ours."""
    path = Path(root) / BUILD_INFO
    if not path.is_file():
        return None
    return json.loads(path.read_text())
