"""Parametric generators of articulated objects, one module per PartNet category.

``GENERATORS`` maps a category name to its generator; :func:`make_object` returns shape ``shape_id`` of a
category, normalized; :func:`shape_ids` lists a split's shape ids.
"""

from __future__ import annotations

from lerobot_scvla.sim.objects.base import (
    MIN_JOINT_RANGE,
    OBJECT_RADIUS,
    Box,
    Cylinder,
    Joint,
    ObjectDescription,
    ObjectGenerator,
    Part,
    Primitive,
    Rect,
)
from lerobot_scvla.sim.objects.box import BoxGenerator
from lerobot_scvla.sim.objects.laptop import LaptopGenerator
from lerobot_scvla.sim.objects.microwave import MicrowaveGenerator
from lerobot_scvla.sim.objects.refrigerator import RefrigeratorGenerator
from lerobot_scvla.sim.objects.storage_furniture import StorageFurnitureGenerator
from lerobot_scvla.sim.objects.trash_can import TrashCanGenerator

GENERATORS: dict[str, ObjectGenerator] = {
    g.category: g
    for g in (
        StorageFurnitureGenerator(),
        RefrigeratorGenerator(),
        MicrowaveGenerator(),
        LaptopGenerator(),
        BoxGenerator(),
        TrashCanGenerator(),
    )
}
"""The categories with a procedural generator, in the benchmark's order of implementation."""

PROCEDURAL_CATEGORIES: tuple[str, ...] = tuple(GENERATORS)


def get_generator(category: str) -> ObjectGenerator:
    """The generator of ``category``.

    Raises:
        ValueError: naming the categories that have one.
    """
    try:
        return GENERATORS[category]
    except KeyError:
        raise ValueError(
            f"No procedural generator for {category!r} yet; available: {', '.join(PROCEDURAL_CATEGORIES)}."
        ) from None


def make_object(category: str, shape_id: int) -> ObjectDescription:
    """Shape ``shape_id`` of ``category``, normalized to :data:`OBJECT_RADIUS` at the origin."""
    return get_generator(category).make(shape_id)


def shape_ids(category: str, split: str) -> list[int]:
    """The shape ids of ``category`` in ``split`` (``test_b`` shares ``test``'s)."""
    return get_generator(category).shape_ids(split)


__all__ = [
    "GENERATORS",
    "MIN_JOINT_RANGE",
    "OBJECT_RADIUS",
    "PROCEDURAL_CATEGORIES",
    "Box",
    "Cylinder",
    "Joint",
    "ObjectDescription",
    "ObjectGenerator",
    "Part",
    "Primitive",
    "Rect",
    "get_generator",
    "make_object",
    "shape_ids",
]
