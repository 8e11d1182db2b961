"""PartNet-Mobility objects from a local folder, as :class:`~lerobot_scvla.sim.objects.ObjectDescription` s.

A PartNet-Mobility object is a folder with ``mobility.urdf``, ``textured_objs/*.obj``, ``semantics.txt``
(``link_0 hinge door`` per line), ``mobility_v2.json`` (the joint annotations) and ``meta.json``
(``{"model_cat": "StorageFurniture", ...}``). :func:`load_partnet_object` turns one into the same description
the procedural generators return, so the world, the labels, the oracle, the env and the builders use it
unchanged (``--env.assets=<folder>`` / ``--assets=<folder>``).

What the loader does, in order:

1. **Category** from ``meta.json``'s ``model_cat`` (PartNet's CamelCase; an unknown one is an error).
2. **Kinematics** from ``mobility.urdf``: every link's frame with every joint at its closed limit, the one
   nearest the modelled pose ``q = 0`` (the lower limit unless ``|upper| < |lower|``, then the joint is
   flipped so that it still opens towards ``+q``). Each revolute / prismatic joint whose parent chain to the
   root is fixed becomes a part (its child link plus the links fixed to it), moving from ``q = 0`` (the closed
   limit) to ``upper - lower``; links on fixed joints to the root form the base. Nested movable joints are
   frozen into their part, continuous joints (knobs, wheels: not opened by a pull) into their parent; both
   are noted.
3. **Fixed joints that the semantics call movable** (``semantics.txt`` says ``hinge`` or ``slider``): rebuilt
   from ``mobility_v2.json``'s ``jointData`` (axis in the link's mesh coordinates, limits in degrees or mesh
   units) with a warning, or left fixed with a warning when there is no usable joint data.
4. **Meshes**: one convex hull per mesh file of a link's collision (else visual) elements, as SAPIEN's
   ``add_convex_collision_from_file`` builds it; the labels ray-cast the same hulls. A missing, unreadable or
   degenerate mesh is skipped with a warning; a link left without any mesh is dropped (a part) or an error
   (the base). The visual meshes are rendered as they are.
5. **Scale**: normalized like every object (closed-state bounding box centred at the origin, half-diagonal
   :data:`~lerobot_scvla.sim.objects.OBJECT_RADIUS`). A part whose range is then below
   :data:`~lerobot_scvla.sim.objects.MIN_JOINT_RANGE` is excluded as a target.
6. **Drift**: each part is stepped at rest against the base with contacts on (no gravity, no drive, joint
   free both ways) for :data:`DRIFT_STEPS`; a part that moves by more than :data:`DRIFT_TOLERANCE`, or whose
   first contacts with the base are deeper than that (it interpenetrates the base at rest), is excluded as a
   target with a warning. Hulls are read back from PhysX's cooking first (it simplifies big hulls). The
   world itself never lets parts collide, so the part still renders and moves, but its region would sit
   inside the base.
7. **Affordance region** (the rule): the pull direction ``n`` is the slide axis (prismatic) or, for a hinge,
   the mean direction in which the link's far half (vertices with at least half the largest lever) moves as
   the joint opens. Among the link's hull faces whose normal is within :data:`REGION_ANGLE_DEG` of ``n``,
   those within :data:`FACE_DEPTH` (of the object radius) of the outermost one along ``n`` are kept, and the
   largest group of parallel faces among them is the movable face: its normal is the part's ``normal``, and
   its faces, rasterized into rectangles, minus a hinge strip of :data:`HINGE_STRIP` of the face's largest
   lever (revolute), are the region. A part with no such face is excluded.
8. **Very many links**: more than :data:`MAX_TARGETS` targets keeps the ones with the largest regions (the
   others frozen into the base), with a warning.

Shapes of a folder: :func:`partnet_index` groups the objects of a folder (or the single object a folder is) by
category; shape ``i`` of a category is its ``i``-th object by model id, and the seeded hash of
:func:`lerobot_scvla.scenes.shape_in_split` on the model id splits them into train and test.


Modules, one step each: :mod:`.urdf` (reading the annotation files), :mod:`.joints` (step 3 and the flips of
step 2), :mod:`.meshes` (step 4), :mod:`.drift` (step 6), :mod:`.regions` (step 7), :mod:`.loader` (the
steps in order, and the cache), :mod:`.index` (a folder's objects and their split) and :mod:`.source` (the
folder as an :class:`~lerobot_scvla.sim.objects.source.ObjectSource`).
"""

from __future__ import annotations

from lerobot_scvla.sim.partnet.drift import DRIFT_STEPS, DRIFT_TOLERANCE
from lerobot_scvla.sim.partnet.errors import PartNetError, PartNetWarning
from lerobot_scvla.sim.partnet.index import (
    is_partnet_object,
    model_key,
    partnet_categories,
    partnet_index,
    partnet_shape_ids,
)
from lerobot_scvla.sim.partnet.loader import MAX_TARGETS, OPEN_NOUNS, PartNetObject, load_partnet_object
from lerobot_scvla.sim.partnet.meshes import read_obj_vertices
from lerobot_scvla.sim.partnet.regions import FACE_DEPTH, GRID, HINGE_STRIP, REGION_ANGLE_DEG
from lerobot_scvla.sim.partnet.source import PartNetSource, make_partnet_object
from lerobot_scvla.sim.sources import categories_with_assets  # kept here for older imports

__all__ = [
    "DRIFT_STEPS",
    "DRIFT_TOLERANCE",
    "FACE_DEPTH",
    "GRID",
    "HINGE_STRIP",
    "MAX_TARGETS",
    "OPEN_NOUNS",
    "REGION_ANGLE_DEG",
    "PartNetError",
    "PartNetObject",
    "PartNetSource",
    "PartNetWarning",
    "categories_with_assets",
    "is_partnet_object",
    "load_partnet_object",
    "make_partnet_object",
    "model_key",
    "partnet_categories",
    "partnet_index",
    "partnet_shape_ids",
    "read_obj_vertices",
]
