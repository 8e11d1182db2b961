"""Stage modules; importing them registers the stages (run order is each stage's ``order``)."""

from lerobot_scvla.pipeline.stages import (  # noqa: F401
    build,
    cpl,
    doctor,
    evaluate,
    experts,
    oracle,
    relabel,
    render,
    train,
    visualize,
)
