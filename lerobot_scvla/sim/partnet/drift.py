"""The at-rest check: whether a part stays put with contacts on, as SAPIEN simulates it (PhysX, CPU).

SAPIEN's URDF loader turns off the collisions between a link and its parent: a door that touches (or, in the
meshes, slightly overlaps) its frame is not pushed by it. Every part here hangs off the base, so a part is
checked against the other parts only: each is stepped at rest with contacts on (no gravity, no drive, joint
free both ways) for :data:`DRIFT_STEPS`; the loader excludes a part that moves by more than
:data:`DRIFT_TOLERANCE`, or whose first contacts with another part are deeper than that (the two
interpenetrate at rest). ``parent_collisions=True`` also checks against the base (stricter than SAPIEN).
:func:`as_cooked` reads hulls back from PhysX's cooking first (it simplifies big hulls).

Both run in one physics-only SAPIEN Scene of this module, created on first use (SAPIEN is imported lazily).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.sim.objects.mesh import Mesh
from lerobot_scvla.sim.rotations import frame_with_x, quat_from_matrix
from lerobot_scvla.sim.suction import DEFAULT_SUCTION

DRIFT_STEPS = 125
"""Physics steps (at the world's 250 Hz: 0.5 s) a part is left at rest to see whether it drifts."""
DRIFT_TOLERANCE = 0.02
"""A part that moves by more than this at rest (m or rad), or starts deeper than this inside what it collides
with (m), normalized object, is excluded as a target."""

_CHECK_SCENE = None


@dataclass(frozen=True)
class RestingPart:
    """A part to check at rest.

    Attributes:
        meshes: its hulls (object frame, closed state).
        kind: its joint's kind, ``revolute`` or ``prismatic``.
        axis: the joint's axis (object frame).
        origin: a point on the joint's axis (object frame).
        joint_range: the joint is free over ``[-joint_range, joint_range]``.
    """

    meshes: list[Mesh]
    kind: str
    axis: NDArray[np.float64]
    origin: NDArray[np.float64]
    joint_range: float


def _check_scene() -> Any:
    import sapien

    global _CHECK_SCENE

    if _CHECK_SCENE is None:
        _CHECK_SCENE = sapien.Scene([sapien.physx.PhysxCpuSystem()])
        _CHECK_SCENE.set_timestep(DEFAULT_SUCTION.timestep)
    return _CHECK_SCENE


def as_cooked(meshes: list[Mesh]) -> list[Mesh]:
    """The meshes as PhysX cooks them, so the labels ray-cast exactly what PhysX collides with.

    PhysX simplifies a hull of over 255 vertices (or with near-coplanar faces); such a hull is replaced by the
    simplified one.
    """
    import sapien

    if not meshes:
        return meshes
    scene = _check_scene()
    ab = scene.create_actor_builder()
    for m in meshes:
        ab.add_convex_collision_from_file(m.collision_file(), sapien.Pose())
    actor = ab.build_static(name="cook")
    shapes = actor.find_component_by_type(sapien.physx.PhysxRigidStaticComponent).get_collision_shapes()
    out = []
    for m, shape in zip(meshes, shapes, strict=True):
        v = np.asarray(shape.get_vertices(), dtype=np.float64) * np.asarray(shape.get_scale())
        same = v.shape[0] == m.vertices.shape[0]
        same = same and np.allclose(np.sort(v, 0), np.sort(m.vertices, 0), atol=1e-5)
        out.append(m if same else Mesh.from_points(v, m.colour, m.visual_file, m.visual_transform, m.source))
    scene.remove_entity(actor)
    return out


def drift(base: list[Mesh], parts: Sequence[RestingPart], parent_collisions: bool = False) -> list[float]:
    """Each part's largest joint motion when left at rest with contacts (no gravity).

    Parts collide with each other (each is its own articulation, as if with the others fixed), and with the
    base only with ``parent_collisions``. A part's value is also at least the depth of its first contacts.
    """
    if len(parts) < 2 and not parent_collisions:
        return [0.0] * len(parts)
    import sapien

    scene = _check_scene()

    ab = scene.create_actor_builder()
    # Parts are in group 2 and touch group 2 (each other); the base (group 1) touches them only when asked.
    ab.collision_groups = [1, 2 if parent_collisions else 0, 0, 0]
    for m in base:
        ab.add_convex_collision_from_file(m.collision_file(), sapien.Pose(), density=200.0)
    static = ab.build_static(name="drift_base")
    arts = []
    for part in parts:
        rng = part.joint_range
        art_b = scene.create_articulation_builder()
        root = art_b.create_link_builder()
        root.set_mass_and_inertia(1.0, sapien.Pose(), [1e-3, 1e-3, 1e-3])
        link = art_b.create_link_builder(root)
        link.collision_groups = [2, 3 if parent_collisions else 2, 0, 0]
        for m in part.meshes:
            link.add_convex_collision_from_file(m.collision_file(), sapien.Pose(), density=200.0)
        fr = sapien.Pose(part.origin, quat_from_matrix(frame_with_x(part.axis)))
        link.set_joint_properties(part.kind, [[-rng, rng]], fr, fr, friction=0.0, damping=1.0)
        art = art_b.build(fix_root_link=True)
        for lk in art.get_links():
            lk.disable_gravity = True
        art.set_qpos(np.zeros(1, dtype=np.float32))
        arts.append(art)
    out = [0.0] * len(arts)
    # A penetrating part is pushed out (drift); how deep it starts inside what it touches counts too, so
    # that a part the solver frees slowly is still caught.
    link_of = {art.get_links()[1].entity.per_scene_id: k for k, art in enumerate(arts)}
    for step in range(DRIFT_STEPS):
        scene.step()
        if step == 0:
            for contact in scene.get_contacts():
                ks = [link_of.get(b.entity.per_scene_id) for b in contact.bodies]
                if contact.points:
                    depth = -min(float(pt.separation) for pt in contact.points)
                    for k in ks:
                        if k is not None:
                            out[k] = max(out[k], depth)
        for k, art in enumerate(arts):
            out[k] = max(out[k], float(abs(art.get_qpos()[0])))
    for art in arts:
        scene.remove_articulation(art)
    scene.remove_entity(static)
    return out


__all__ = ["DRIFT_STEPS", "DRIFT_TOLERANCE", "RestingPart", "as_cooked", "drift"]
