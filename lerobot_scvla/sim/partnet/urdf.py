"""Reading an object folder's annotation files, as they are (no repair, no normalization).

* ``mobility.urdf``: links (their visual and collision geometry) and joints (:func:`parse_urdf`).
* ``semantics.txt``: ``link_0 hinge door`` per line (:func:`read_semantics`).
* ``mobility_v2.json``: the joint annotations (:func:`read_mobility`).
* ``meta.json``: the category, ``model_cat`` (:func:`read_category`).
"""

from __future__ import annotations

import json
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.categories import ALL_CATEGORIES
from lerobot_scvla.sim.partnet.errors import PartNetError
from lerobot_scvla.sim.rotations import rpy_matrix


@dataclass
class UrdfGeom:
    """One ``<visual>`` or ``<collision>`` element of a link.

    Attributes:
        kind: ``mesh``, ``box``, ``cylinder`` or ``sphere``.
        transform: ``(4, 4)`` geometry frame -> link frame.
        filename: the mesh file (``mesh`` only), relative to the object's folder.
        scale: the mesh's scale.
        size: the box's size, ``(radius, length, 0)`` of a cylinder or ``(radius, 0, 0)`` of a sphere.
    """

    kind: str
    transform: NDArray[np.float64]
    filename: str = ""
    scale: NDArray[np.float64] = field(default_factory=lambda: np.ones(3))
    size: NDArray[np.float64] = field(default_factory=lambda: np.ones(3))


@dataclass
class UrdfLink:
    """A URDF link: its name, visual and collision elements."""

    name: str
    visuals: list[UrdfGeom] = field(default_factory=list)
    collisions: list[UrdfGeom] = field(default_factory=list)


@dataclass
class UrdfJoint:
    """A URDF joint.

    Attributes:
        name: its name.
        kind: ``revolute``, ``prismatic``, ``continuous``, ``fixed``, ...
        parent: the parent link's name.
        child: the child link's name.
        origin: ``(4, 4)`` child joint frame in the parent link's frame.
        axis: the unit axis, in the joint frame.
        lower: the lower limit.
        upper: the upper limit.
        note: the child's label in ``semantics.txt`` (set when the joints are repaired).
    """

    name: str
    kind: str
    parent: str
    child: str
    origin: NDArray[np.float64]
    axis: NDArray[np.float64]
    lower: float = 0.0
    upper: float = 0.0
    note: str = ""


def _floats(text: str | None, n: int, default: float = 0.0) -> NDArray[np.float64]:
    if not text:
        return np.full(n, default)
    vals = [float(x) for x in text.split()]
    if len(vals) != n:
        raise ValueError(f"expected {n} numbers, got {text!r}")
    return np.asarray(vals)


def _origin(elem: ET.Element | None) -> NDArray[np.float64]:
    t = np.eye(4)
    if elem is not None:
        t[:3, :3] = rpy_matrix(_floats(elem.get("rpy"), 3))
        t[:3, 3] = _floats(elem.get("xyz"), 3)
    return t


def _geoms(link: ET.Element, tag: str) -> list[UrdfGeom]:
    out = []
    for el in link.findall(tag):
        g = el.find("geometry")
        if g is None:
            continue
        t = _origin(el.find("origin"))
        mesh, box, cyl, sph = g.find("mesh"), g.find("box"), g.find("cylinder"), g.find("sphere")
        if mesh is not None:
            out.append(UrdfGeom("mesh", t, mesh.get("filename", ""), _floats(mesh.get("scale"), 3, 1.0)))
        elif box is not None:
            out.append(UrdfGeom("box", t, size=_floats(box.get("size"), 3, 1.0)))
        elif cyl is not None:
            r, ln = float(cyl.get("radius", 1.0)), float(cyl.get("length", 1.0))
            out.append(UrdfGeom("cylinder", t, size=np.array([r, ln, 0.0])))
        elif sph is not None:
            out.append(UrdfGeom("sphere", t, size=np.array([float(sph.get("radius", 1.0)), 0.0, 0.0])))
    return out


def parse_urdf(path: Path) -> tuple[dict[str, UrdfLink], list[UrdfJoint]]:
    """The links (by name) and joints of a URDF; a joint's axis is unit (``x`` when it has none).

    Raises:
        PartNetError: if the file is not a readable URDF, has no links, or a joint lacks a parent or child.
    """
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise PartNetError(f"{path}: not a readable URDF ({exc}).") from exc
    links = {}
    for el in root.findall("link"):
        name = el.get("name", "")
        links[name] = UrdfLink(name, _geoms(el, "visual"), _geoms(el, "collision"))
    joints = []
    for el in root.findall("joint"):
        parent, child = el.find("parent"), el.find("child")
        if parent is None or child is None:
            raise PartNetError(f"{path}: joint {el.get('name')!r} has no parent or child.")
        axis_el, limit = el.find("axis"), el.find("limit")
        axis = _floats(axis_el.get("xyz") if axis_el is not None else None, 3, 0.0)
        if not np.any(axis):
            axis = np.array([1.0, 0.0, 0.0])
        lo = float(limit.get("lower", 0.0)) if limit is not None else 0.0
        hi = float(limit.get("upper", 0.0)) if limit is not None else 0.0
        joints.append(
            UrdfJoint(
                el.get("name", ""),
                el.get("type", "fixed"),
                parent.get("link", ""),
                child.get("link", ""),
                _origin(el.find("origin")),
                axis / np.linalg.norm(axis),
                lo,
                hi,
            )
        )
    if not links:
        raise PartNetError(f"{path}: the URDF has no links.")
    return links, joints


def read_semantics(folder: Path) -> dict[str, tuple[str, str]]:
    """``link name -> (joint type, label)`` from ``semantics.txt`` (empty if absent)."""
    path = folder / "semantics.txt"
    out: dict[str, tuple[str, str]] = {}
    if path.is_file():
        for line in path.read_text(errors="replace").splitlines():
            words = line.split()
            if len(words) >= 3:
                out[words[0]] = (words[1], words[2])
    return out


def read_mobility(folder: Path) -> dict[str, dict]:
    """``link name -> mobility_v2.json entry`` (``link_{id}``; empty if absent or unreadable)."""
    path = folder / "mobility_v2.json"
    if not path.is_file():
        return {}
    try:
        entries = json.loads(path.read_text())
    except (json.JSONDecodeError, OSError, UnicodeDecodeError):
        return {}
    return {f"link_{e['id']}": e for e in entries if isinstance(e, dict) and "id" in e}


CATEGORY_MAP_ENV = "LEROBOT_SCVLA_PARTNET_CATEGORY_MAP"
"""``Oven=Microwave,CoffeeMachine=Microwave``: PartNet categories outside the benchmark mapped onto one of its
categories (the default of every ``category_map`` argument)."""


def parse_category_map(text: str | None) -> dict[str, str]:
    """``"Oven=Microwave, Fan=Switch"`` -> ``{"Oven": "Microwave", "Fan": "Switch"}`` (targets checked).

    Raises:
        PartNetError: for an entry without ``=`` or a target that is not a benchmark category.
    """
    out: dict[str, str] = {}
    for entry in (text or "").replace(";", ",").split(","):
        if not entry.strip():
            continue
        src, sep, dst = entry.partition("=")
        if not sep or not src.strip() or not dst.strip():
            raise PartNetError(
                f"category map entry {entry.strip()!r}: expected PartNetCategory=BenchmarkCategory."
            )
        if dst.strip() not in ALL_CATEGORIES:
            raise PartNetError(
                f"category map entry {entry.strip()!r}: {dst.strip()!r} is not a benchmark category "
                f"({', '.join(ALL_CATEGORIES)})."
            )
        out[src.strip()] = dst.strip()
    return out


def default_category_map() -> dict[str, str]:
    """The category map of :data:`CATEGORY_MAP_ENV` (empty when unset)."""
    return parse_category_map(os.environ.get(CATEGORY_MAP_ENV))


def read_meta(folder: Path) -> tuple[str, str]:
    """``(model_cat, model id)`` from ``meta.json``, as written (the model id: ``anno_id``, else the folder).

    Raises:
        PartNetError: if ``meta.json`` is missing or unreadable, or has no ``model_cat``.
    """
    meta = folder / "meta.json"
    try:
        data = json.loads(meta.read_text())
    except FileNotFoundError:
        raise PartNetError(f"{meta}: missing (it names the category, model_cat).") from None
    except (json.JSONDecodeError, OSError, UnicodeDecodeError) as exc:
        raise PartNetError(f"{meta}: not readable JSON ({exc}).") from exc
    cat = data.get("model_cat") if isinstance(data, dict) else None
    if not cat:
        raise PartNetError(f"{meta}: no model_cat (the PartNet category).")
    return str(cat), str(data.get("anno_id", folder.name))


def benchmark_category(raw: str, category_map: dict[str, str] | None = None) -> str | None:
    """The benchmark category of PartNet's ``model_cat`` (matched loosely, then mapped), or ``None``."""
    mapping = default_category_map() if category_map is None else category_map
    if raw in mapping:
        return mapping[raw]
    if raw in ALL_CATEGORIES:
        return raw
    return {c.lower(): c for c in ALL_CATEGORIES}.get(raw.replace(" ", "").replace("_", "").lower())


def read_category(folder: Path, category_map: dict[str, str] | None = None) -> tuple[str, str]:
    """``(benchmark category, model id)`` from ``meta.json`` (:func:`read_meta`, :func:`benchmark_category`).

    Raises:
        PartNetError: if ``meta.json`` is missing or unreadable, or its category is not a benchmark one (the
            message names the flag that maps it onto one).
    """
    cat, model_id = read_meta(folder)
    fixed = benchmark_category(cat, category_map)
    if fixed is None:
        raise PartNetError(
            f"{folder / 'meta.json'}: model_cat={cat!r} is not one of the benchmark's categories "
            f"({', '.join(ALL_CATEGORIES)}); map it onto one with {CATEGORY_MAP_ENV}={cat}=<Category> "
            f"(or scvla-partnet-index --category_map {cat}=<Category>)."
        )
    return fixed, model_id


__all__ = [
    "CATEGORY_MAP_ENV",
    "UrdfGeom",
    "UrdfJoint",
    "UrdfLink",
    "benchmark_category",
    "default_category_map",
    "parse_category_map",
    "parse_urdf",
    "read_category",
    "read_meta",
    "read_mobility",
    "read_semantics",
]
