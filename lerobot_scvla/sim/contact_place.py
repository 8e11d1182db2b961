"""Where a failed attempt's contact lay, from the scene's geometry (no simulation), to read cause errors by.

A cause answer is judged against labels that depend on where the approach touched
(:func:`lerobot_scvla.sim.labels.label_pose`): on the target's affordance region, on the target part off
it, on the object's body, on another part, or on nothing but the floor. :func:`contact_place` names that
place and how far the contact's image point is from the region's edge, in pixels of the scene's camera, so
that a held-out figure can say whether the wrong answers sit at the region's edge (an ambiguous question
at the image's resolution) or anywhere (examples/figure_slow_system.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from lerobot_scvla.pose import POINT, project_point
from lerobot_scvla.sim.labels import BASE_LINK, NO_LINK, affordance_mask, label_pose
from lerobot_scvla.sim.spec import SceneSpec

ON_REGION = "on the region"
OFF_REGION = "on the target part, off the region"
ON_BODY = "on the object's body"
OTHER_PART = "on another part"
NOTHING = "on nothing (the floor)"
PLACES = (ON_REGION, OFF_REGION, ON_BODY, OTHER_PART, NOTHING)
"""Every place :func:`contact_place` names."""

__all__ = [
    "NOTHING",
    "OFF_REGION",
    "ON_BODY",
    "ON_REGION",
    "OTHER_PART",
    "PLACES",
    "ContactPlace",
    "contact_place",
]


@dataclass(frozen=True)
class ContactPlace:
    """Where one attempt touched.

    Attributes:
        place: one of :data:`PLACES`.
        edge_px: signed distance in pixels from the contact's image point to the region's edge as the camera
            sees it: negative inside the seen region, positive outside; ``nan`` when no pixel of the region
            is seen or the point projects outside the image.
        rotation_error_deg: the angle between the pose's up and the movable plane's inward normal.
    """

    place: str
    edge_px: float
    rotation_error_deg: float


def contact_place(spec: SceneSpec, pose_cam: ArrayLike) -> ContactPlace:
    """Where the camera-frame pose ``pose_cam`` (9 floats) touches scene ``spec``.

    The contact is where :func:`~lerobot_scvla.sim.labels.label_pose` says the approach touches (the pose's
    point when it touches nothing); its image point is measured against the seen region's pixels
    (:func:`~lerobot_scvla.sim.labels.affordance_mask`).
    """
    from scipy.ndimage import distance_transform_edt

    pose = np.asarray(pose_cam, dtype=np.float64).reshape(9)
    label = label_pose(spec, pose)
    touched = int(label.touched)
    if touched == spec.target:
        place = OFF_REGION if label.position_error else ON_REGION
    elif touched == BASE_LINK:
        place = ON_BODY
    elif touched == NO_LINK:
        place = NOTHING
    else:
        place = OTHER_PART
    cam = spec.camera
    contact = np.asarray(label.contact_world, dtype=np.float64)
    point_cam = contact @ cam.rotation.T + cam.extrinsics[:, 3] if np.isfinite(contact).all() else pose[POINT]
    region = affordance_mask(spec)
    u, v = np.floor(project_point(point_cam, cam.intrinsics)).astype(int)
    edge = float("nan")
    if region.any() and point_cam[2] > 0 and 0 <= u < cam.width and 0 <= v < cam.height:
        edge = (
            -float(distance_transform_edt(region)[v, u])
            if region[v, u]
            else float(distance_transform_edt(~region)[v, u])
        )
    return ContactPlace(place, edge, float(label.rotation_error_deg))
