"""Where a scene's objects come from: the interface the scene spec draws objects through.

An :class:`ObjectSource` lists the categories it has, the shape ids of a category in a split, and makes the
normalized :class:`~lerobot_scvla.sim.objects.base.ObjectDescription` of ``(category, shape_id)``. Two
implement it: :class:`ProceduralSource` (the parametric generators; the instance is
:data:`~lerobot_scvla.sim.objects.PROCEDURAL_SOURCE`) and :class:`~lerobot_scvla.sim.partnet.PartNetSource`
(a folder of PartNet-Mobility objects); :func:`~lerobot_scvla.sim.sources.object_source` picks one from a
scene's ``assets`` flag.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol, runtime_checkable

from lerobot_scvla.sim.objects.base import ObjectDescription, ObjectGenerator


@runtime_checkable
class ObjectSource(Protocol):
    """A set of objects: categories, each with shape ids split into train and test.

    A shape is a pure function of ``(category, shape_id)``; ``test_b`` shares ``test``'s shape ids.
    """

    def categories(self) -> list[str]:
        """The categories this source has objects of, in its order."""
        ...

    def shape_ids(self, category: str, split: str) -> list[int]:
        """The shape ids of ``category`` in ``split`` (``train``, ``test`` or ``test_b``).

        Raises:
            ValueError: if the source has no object of ``category`` (or, for a folder, none in ``split``).
        """
        ...

    def make(self, category: str, shape_id: int) -> ObjectDescription:
        """Shape ``shape_id`` of ``category``, normalized, its ``shape_id`` set.

        Normalized: the closed state's bounding box is centred at the origin, its half-diagonal
        :data:`~lerobot_scvla.sim.objects.base.OBJECT_RADIUS`.

        Raises:
            ValueError: if there is no such category or shape id.
        """
        ...


class ProceduralSource(ObjectSource):
    """The parametric generators, one per category.

    Args:
        generators: ``category -> generator``, in the order :meth:`categories` lists them.
    """

    def __init__(self, generators: Mapping[str, ObjectGenerator]) -> None:
        self.generators = generators

    def generator(self, category: str) -> ObjectGenerator:
        """The generator of ``category``.

        Raises:
            ValueError: naming the categories that have one.
        """
        try:
            return self.generators[category]
        except KeyError:
            raise ValueError(
                f"No procedural generator for {category!r} yet; available: {', '.join(self.generators)}."
            ) from None

    def categories(self) -> list[str]:
        """Every category with a generator, in the generators' order."""
        return list(self.generators)

    def shape_ids(self, category: str, split: str) -> list[int]:
        """The shape ids of ``category`` in ``split`` (``test_b`` shares ``test``'s)."""
        return self.generator(category).shape_ids(split)

    def make(self, category: str, shape_id: int) -> ObjectDescription:
        """Shape ``shape_id`` of ``category``, normalized to the object radius at the origin."""
        return self.generator(category).make(shape_id)

    def __repr__(self) -> str:
        return f"ProceduralSource({len(self.generators)} categories)"


__all__ = ["ObjectSource", "ProceduralSource"]
