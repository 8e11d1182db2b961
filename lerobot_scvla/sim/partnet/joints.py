"""The joints as the loader uses them: every movable one opening towards ``+q`` from its closed limit.

:func:`repair_joints` checks that the joints name known links, rebuilds the fixed joints that
``semantics.txt`` calls a ``hinge`` or ``slider`` from ``mobility_v2.json``'s ``jointData`` (axis in the
link's mesh coordinates, limits in degrees or mesh units; left fixed when there is no usable joint data,
with a warning either way), and flips a joint whose closed limit (the one nearest the modelled pose
``q = 0``) is its upper one, so that it still opens towards ``+q``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.sim.partnet.errors import PartNetError
from lerobot_scvla.sim.partnet.urdf import UrdfJoint, UrdfLink, read_mobility, read_semantics


def repair_joints(
    folder: Path, links: dict[str, UrdfLink], joints: list[UrdfJoint], warn: Callable[[str], None]
) -> list[UrdfJoint]:
    """The joints of the object in ``folder``, repaired (see the module); ``warn`` reports each repair.

    Each joint's ``note`` is set to its child's ``semantics.txt`` label. A rebuilt joint's child link keeps
    its place: its geometry frames (in ``links``) and its children's joint origins are compensated.

    Raises:
        PartNetError: if a joint names an unknown link.
    """
    sem, mob = read_semantics(folder), read_mobility(folder)
    moved_frames: dict[str, NDArray[np.float64]] = {}
    out = []
    for j in joints:
        if j.child not in links or j.parent not in links:
            raise PartNetError(f"{folder / 'mobility.urdf'}: joint {j.name!r} names an unknown link.")
        s_kind, s_label = sem.get(j.child, ("", ""))
        j.note = s_label
        if j.kind == "fixed" and s_kind in ("hinge", "slider"):
            rebuilt = _from_mobility(j, mob.get(j.child), s_kind, links[j.child], moved_frames)
            if rebuilt is None:
                warn(
                    f"{j.child} is fixed in mobility.urdf but semantics.txt calls it a {s_kind} "
                    f"({s_label}); "
                    "mobility_v2.json has no usable joint data, so it stays fixed"
                )
            else:
                warn(
                    f"{j.child} is fixed in mobility.urdf but semantics.txt calls it a {s_kind} "
                    f"({s_label}); "
                    "its joint was rebuilt from mobility_v2.json"
                )
                j = rebuilt
        if j.kind in ("revolute", "prismatic") and abs(j.upper) < abs(j.lower):
            # The closed state is the limit nearest the modelled pose (q = 0): open the other way.
            j = replace(j, axis=-j.axis, lower=-j.upper, upper=-j.lower)
        out.append(j)
    for j in out:  # children of a link whose frame was moved keep their place
        if j.parent in moved_frames:
            j.origin = moved_frames[j.parent] @ j.origin
    return out


def _from_mobility(
    j: UrdfJoint,
    entry: dict | None,
    kind: str,
    link: UrdfLink,
    moved_frames: dict[str, NDArray[np.float64]],
) -> UrdfJoint | None:
    """A revolute / prismatic joint from ``mobility_v2.json``'s axis (in the link's mesh coordinates)."""
    try:
        data = entry["jointData"]  # type: ignore[index]
        o = np.asarray(data["axis"]["origin"], dtype=np.float64).reshape(3)
        d = np.asarray(data["axis"]["direction"], dtype=np.float64).reshape(3)
        lim = data.get("limit", {})
        a, b = float(lim.get("a", 0.0)), float(lim.get("b", 0.0))
        no_limit = bool(lim.get("noLimit", False))
    except (KeyError, TypeError, ValueError):
        return None
    if not np.isfinite(o).all() or not np.isfinite(d).all() or np.linalg.norm(d) < 1e-9:
        return None
    geoms = link.visuals or link.collisions
    mesh_to_link = geoms[0].transform if geoms else np.eye(4)
    # The joint frame sits at the axis origin, x along the axis; the link frame is unchanged.
    t = j.origin @ mesh_to_link
    origin_parent = t[:3, :3] @ o + t[:3, 3]
    axis_parent = t[:3, :3] @ (d / np.linalg.norm(d))
    if kind == "hinge":
        if no_limit:
            return replace(j, kind="continuous")
        lo, hi = sorted((math.radians(a), math.radians(b)))
        new_kind = "revolute"
    else:
        if no_limit:
            return None
        lo, hi = sorted((a, b))
        new_kind = "prismatic"
    # Express as a URDF joint: frame origin at the axis point, axis in that (parent-aligned) frame, and
    # the link's own frame expressed relative to it.
    jo = np.eye(4)
    jo[:3, :3] = j.origin[:3, :3]
    jo[:3, 3] = origin_parent
    j2 = replace(j, kind=new_kind, axis=np.linalg.inv(jo[:3, :3]) @ axis_parent, lower=lo, upper=hi)
    j2.origin = jo
    # The link must stay where it was: compensate in its geometry frames.
    comp = np.linalg.inv(jo) @ j.origin
    for g in link.visuals + link.collisions:
        g.transform = comp @ g.transform
    moved_frames[j.child] = comp  # joints hanging off this link move with its frame
    return j2


__all__ = ["repair_joints"]
