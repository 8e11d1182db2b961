"""Stage modules, imported in run order (each registers itself)."""

from lerobot_scvla.pipeline.stages import doctor, render  # noqa: F401
