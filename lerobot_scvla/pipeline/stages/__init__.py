"""Stage modules; importing them registers the stages (run order is each stage's ``order``)."""

from lerobot_scvla.pipeline.stages import doctor, oracle, render  # noqa: F401
