"""Parametric generators of articulated objects, one module per PartNet category.

``GENERATORS`` maps a category name to its generator; :func:`make_object` returns shape ``shape_id`` of a
category, normalized; :func:`shape_ids` lists a split's shape ids. :data:`PROCEDURAL_SOURCE` is the
generators as an :class:`~lerobot_scvla.sim.objects.source.ObjectSource`, the interface the scene spec draws
objects through.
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
from lerobot_scvla.sim.objects.bottle import BottleGenerator
from lerobot_scvla.sim.objects.box import BoxGenerator
from lerobot_scvla.sim.objects.dispenser import DispenserGenerator
from lerobot_scvla.sim.objects.display import DisplayGenerator
from lerobot_scvla.sim.objects.door import DoorGenerator
from lerobot_scvla.sim.objects.faucet import FaucetGenerator
from lerobot_scvla.sim.objects.folding_chair import FoldingChairGenerator
from lerobot_scvla.sim.objects.kettle import KettleGenerator
from lerobot_scvla.sim.objects.kitchen_pot import KitchenPotGenerator
from lerobot_scvla.sim.objects.lamp import LampGenerator
from lerobot_scvla.sim.objects.laptop import LaptopGenerator
from lerobot_scvla.sim.objects.lighter import LighterGenerator
from lerobot_scvla.sim.objects.microwave import MicrowaveGenerator
from lerobot_scvla.sim.objects.mouse import MouseGenerator
from lerobot_scvla.sim.objects.phone import PhoneGenerator
from lerobot_scvla.sim.objects.pliers import PliersGenerator
from lerobot_scvla.sim.objects.refrigerator import RefrigeratorGenerator
from lerobot_scvla.sim.objects.remote import RemoteGenerator
from lerobot_scvla.sim.objects.safe import SafeGenerator
from lerobot_scvla.sim.objects.scissors import ScissorsGenerator
from lerobot_scvla.sim.objects.source import ObjectSource, ProceduralSource
from lerobot_scvla.sim.objects.stapler import StaplerGenerator
from lerobot_scvla.sim.objects.storage_furniture import StorageFurnitureGenerator
from lerobot_scvla.sim.objects.suitcase import SuitcaseGenerator
from lerobot_scvla.sim.objects.switch import SwitchGenerator
from lerobot_scvla.sim.objects.table import TableGenerator
from lerobot_scvla.sim.objects.toaster import ToasterGenerator
from lerobot_scvla.sim.objects.toilet import ToiletGenerator
from lerobot_scvla.sim.objects.trash_can import TrashCanGenerator
from lerobot_scvla.sim.objects.usb import USBGenerator
from lerobot_scvla.sim.objects.washing_machine import WashingMachineGenerator

GENERATORS: dict[str, ObjectGenerator] = {
    g.category: g
    for g in (
        # The first six (their shapes are pinned: tests and datasets depend on them).
        StorageFurnitureGenerator(),
        RefrigeratorGenerator(),
        MicrowaveGenerator(),
        LaptopGenerator(),
        BoxGenerator(),
        TrashCanGenerator(),
        # The other seen categories, in the paper's order.
        SafeGenerator(),
        DoorGenerator(),
        DisplayGenerator(),
        LighterGenerator(),
        MouseGenerator(),
        KitchenPotGenerator(),
        SuitcaseGenerator(),
        PliersGenerator(),
        RemoteGenerator(),
        BottleGenerator(),
        FoldingChairGenerator(),
        ToasterGenerator(),
        LampGenerator(),
        DispenserGenerator(),
        # The unseen categories.
        ToiletGenerator(),
        ScissorsGenerator(),
        TableGenerator(),
        StaplerGenerator(),
        KettleGenerator(),
        USBGenerator(),
        SwitchGenerator(),
        WashingMachineGenerator(),
        FaucetGenerator(),
        PhoneGenerator(),
    )
}
"""All 30 benchmark categories' procedural generators (the first six first, then the paper's order)."""

PROCEDURAL_CATEGORIES: tuple[str, ...] = tuple(GENERATORS)

PROCEDURAL_SOURCE = ProceduralSource(GENERATORS)
"""The generators as an :class:`~lerobot_scvla.sim.objects.source.ObjectSource` (``assets=procedural``)."""


def get_generator(category: str) -> ObjectGenerator:
    """The generator of ``category``.

    Raises:
        ValueError: naming the categories that have one.
    """
    return PROCEDURAL_SOURCE.generator(category)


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
    "PROCEDURAL_SOURCE",
    "Box",
    "Cylinder",
    "Joint",
    "ObjectDescription",
    "ObjectGenerator",
    "ObjectSource",
    "Part",
    "Primitive",
    "ProceduralSource",
    "Rect",
    "get_generator",
    "make_object",
    "shape_ids",
]
