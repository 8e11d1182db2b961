"""PartNet-Mobility objects from a local folder, as :class:`~lerobot_scvla.sim.objects.ObjectDescription` s.

A PartNet-Mobility object is a folder with ``mobility.urdf``, ``textured_objs/*.obj``, ``semantics.txt``
(``link_0 hinge door`` per line), ``mobility_v2.json`` (the joint annotations) and ``meta.json``
(``{"model_cat": "StorageFurniture", ...}``). :func:`load_partnet_object` turns one into the same description
the procedural generators return, so the world, the labels, the oracle, the env and the builders use it
unchanged (``--env.assets=<folder>`` / ``--assets=<folder>``).

What the loader does, in order (docs/partnet.md has the full rules and the measured development set):

1. **Category** from ``meta.json``'s ``model_cat``; a category outside the benchmark is used only when a
   category map puts it onto one (:data:`~.urdf.CATEGORY_MAP_ENV`).
2. **Kinematics** from ``mobility.urdf`` at the closed state (each joint at the limit nearest the modelled
   pose, flipped to open towards ``+q``); fixed joints that ``semantics.txt`` calls movable are rebuilt from
   ``mobility_v2.json``; nested movable joints are frozen into their part, continuous ones into their parent.
3. **Meshes**: one convex hull per mesh file, as SAPIEN's URDF loader builds it (or, opt-in, a cached CoACD
   decomposition: :mod:`.decompose`), read back from PhysX's cooking; bad meshes are skipped with a warning.
4. **Targets** (:mod:`.targets`): a movable link whose joint and ``semantics.txt`` label fit the category's
   task; lids on sliders lift off (range extended to :data:`~.loader.LIFT_OFF_RANGE`).
5. **Scale**: normalized like every object; a target needs a range of :data:`~.loader.MIN_TARGET_RANGE`.
6. **At rest** (:mod:`.drift`): collisions between a link and its parent are off, as in SAPIEN; parts that
   interpenetrate each other at rest are not targets.
7. **Affordance region** (:mod:`.regions`): the part's hull surface facing the way it opens and reachable
   from outside, minus a hinge strip, rasterized into rectangles (Where2Act samples the part's surface).
8. At most :data:`MAX_TARGETS` targets. Loading has a time budget (:func:`~.loader.load_budget`); results
   and failures are cached in the user cache folder (:mod:`.cache`).

Shapes of a folder: :func:`partnet_index` groups the objects of a folder by category; shape ``i`` of a
category is its ``i``-th object by model id; :mod:`.splits` splits them (few objects, split files), and
:func:`partnet_shape_ids` keeps the usable ones (an unusable object is skipped with one warning line and
reported by :func:`~.index.skipped_objects`). ``scvla-partnet-index`` (:mod:`.cli`, :mod:`.catalog`) prints
a folder's index.


Modules, one step each: :mod:`.urdf` (reading the annotation files), :mod:`.joints` (repairs and flips),
:mod:`.meshes` and :mod:`.decompose` (step 3), :mod:`.targets` (step 4), :mod:`.drift` (step 6),
:mod:`.regions` (step 7), :mod:`.loader` (the steps in order, and the caches), :mod:`.index` and
:mod:`.splits` (a folder's objects and their split) and :mod:`.source` (the folder as an
:class:`~lerobot_scvla.sim.objects.source.ObjectSource`).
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
from lerobot_scvla.sim.partnet.regions import GRID, HINGE_STRIP, REGION_ANGLE_DEG
from lerobot_scvla.sim.partnet.source import PartNetSource, make_partnet_object
from lerobot_scvla.sim.sources import categories_with_assets  # kept here for older imports

__all__ = [
    "DRIFT_STEPS",
    "DRIFT_TOLERANCE",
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
