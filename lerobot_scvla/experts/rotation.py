"""The rotation expert (AnyGrasp's role): gripper rotations from the depth point cloud around a contact point.

For a contact pixel, the expert takes the camera-frame points inside a box ``box_px`` pixels around it (the
paper's 5 px at 224 px; the box scales with the image width, :meth:`RotationExpertConfig.half_box`), keeps
the ones on the same surface as the contact (the pixels connected to it without a depth jump larger than
``max_jump`` pixel widths between neighbours, so a part's edge or a gap does not mix two faces), and fits
a plane by PCA: first to the contact's own 3x3 neighbourhood, then to the box points within
``plane_tolerance`` pixel footprints of that seed plane (so a box straddling a fold, two faces meeting
without a depth jump, keeps the contact's face). Then:

* ``up`` = minus the plane's normal (the smallest principal direction, oriented towards the camera): the
  suction cup approaches into the surface;
* ``forward`` = the largest principal direction of the patch projected onto the plane (the direction the
  surface extends most), signed to point along the camera's +x; on an isotropic patch, the camera's x axis
  projected onto the plane;
* ``score`` = planarity ``1 - λ_min / λ_mid`` times the share of the box's pixels that supported the fit.

:meth:`RotationExpert.propose` gives several rotations around one contact: the fit on the whole box, on
the four half-boxes (a contact near an edge gets the rotation of the face it is on), and each with forward
turned by 90° (AnyGrasp returns several grasps too); duplicates within ``dedupe_deg`` are merged, best first.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla import pose as pose_lib
from lerobot_scvla.experts.views import RGBDView


@dataclass
class RotationExpertConfig:
    """How the rotation expert reads the point cloud.

    Attributes:
        box_px: half-size of the box around the contact, in pixels at ``reference_width``.
        reference_width: the image width ``box_px`` refers to (the paper's 224 px input); 0 = no scaling.
        min_half_box: the box's half-size is never below this (pixels).
        max_jump: neighbouring pixels whose depths differ by more than this many pixel widths (the pixel's
            footprint at its depth) are on different surfaces; 4 accepts faces up to ~75° from the view.
        plane_tolerance: box points farther than this many pixel footprints from the plane seeded at the
            contact's 3x3 neighbourhood belong to another face.
        min_points: fewer supporting points than this is no fit.
        dedupe_deg: candidates whose up and forward are both within this of a better one are dropped.
    """

    box_px: float = 5.0
    reference_width: int = 224
    min_half_box: int = 2
    max_jump: float = 4.0
    plane_tolerance: float = 1.5
    min_points: int = 6
    dedupe_deg: float = 5.0

    def half_box(self, width: int) -> int:
        """The box's half-size in pixels for an image ``width`` pixels wide."""
        scale = width / self.reference_width if self.reference_width > 0 else 1.0
        return max(self.min_half_box, int(round(self.box_px * scale)))


@dataclass(frozen=True)
class SurfaceFrame:
    """A gripper rotation fitted to a surface patch.

    Attributes:
        point: ``(3,)`` the contact point (camera frame).
        up: ``(3,)`` unit approach direction (minus the outward normal).
        forward: ``(3,)`` unit, orthogonal to ``up``.
        score: planarity x support in [0, 1].
        pixel: ``(u, v)`` the contact pixel.
    """

    point: NDArray[np.float64]
    up: NDArray[np.float64]
    forward: NDArray[np.float64]
    score: float
    pixel: tuple[int, int]

    @property
    def pose(self) -> NDArray[np.float64]:
        """The 9-float pose (orthonormalized)."""
        return pose_lib.orthonormalize(np.concatenate([self.point, self.up, self.forward]))

    def turned(self) -> SurfaceFrame:
        """The same contact with forward turned by 90° about up."""
        return SurfaceFrame(self.point, self.up, np.cross(self.up, self.forward), self.score, self.pixel)


def fit_plane(
    points: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """PCA of ``(N, 3)`` points: ``(centre, eigenvalues ascending (3,), eigenvectors as columns (3, 3))``."""
    centre = points.mean(axis=0)
    cov = np.cov((points - centre).T) if len(points) > 1 else np.zeros((3, 3))
    values, vectors = np.linalg.eigh(cov)
    return centre, np.maximum(values, 0.0), vectors


def connected_patch(
    view: RGBDView, u: int, v: int, window: tuple[int, int, int, int], max_jump: float
) -> NDArray[np.bool_]:
    """Pixels of ``window = (u0, u1, v0, v1)`` (inclusive) reachable from ``(u, v)`` without a depth jump.

    Two 4-neighbours are connected when both are valid and their depths differ by at most ``max_jump``
    times the pixel's footprint (``depth / fx``).
    """
    u0, u1, v0, v1 = window
    depth = view.depth
    fx = float(view.intrinsics[0, 0])
    inside = np.zeros((v1 - v0 + 1, u1 - u0 + 1), dtype=bool)
    if not view.valid[v, u]:
        return inside
    inside[v - v0, u - u0] = True
    stack = [(u, v)]
    while stack:
        cu, cv = stack.pop()
        z = float(depth[cv, cu])
        tol = max_jump * z / fx
        for nu, nv in ((cu + 1, cv), (cu - 1, cv), (cu, cv + 1), (cu, cv - 1)):
            if u0 <= nu <= u1 and v0 <= nv <= v1 and not inside[nv - v0, nu - u0]:
                nz = float(depth[nv, nu])
                if nz > 0 and abs(nz - z) <= tol:
                    inside[nv - v0, nu - u0] = True
                    stack.append((nu, nv))
    return inside


def surface_frame(
    view: RGBDView,
    u: int,
    v: int,
    half: int,
    config: RotationExpertConfig,
    window: tuple[int, int, int, int] | None = None,
) -> SurfaceFrame | None:
    """The PCA frame of the surface around pixel ``(u, v)`` (see the module docstring), or ``None``.

    Args:
        view: the view.
        u: the contact pixel's column.
        v: the contact pixel's row.
        half: the box's half-size.
        config: the expert's parameters.
        window: ``(u0, u1, v0, v1)`` a sub-box (inclusive bounds) instead of the full one.
    """
    h, w = view.height, view.width
    if not view.valid[v, u]:
        return None
    u0, u1, v0, v1 = window or (u - half, u + half, v - half, v + half)
    u0, u1, v0, v1 = max(0, u0), min(w - 1, u1), max(0, v0), min(h - 1, v1)
    if not (u0 <= u <= u1 and v0 <= v <= v1):
        return None
    pts = view.points[v0 : v1 + 1, u0 : u1 + 1].reshape(-1, 3)
    ok = connected_patch(view, u, v, (u0, u1, v0, v1), config.max_jump).reshape(-1)
    centre_point = view.points[v, u]
    pts = pts[ok]
    if len(pts) < config.min_points:
        return None
    # Seed plane from the contact's own 3x3 neighbourhood, so a box straddling a fold (two faces meeting
    # without a depth jump) keeps the contact's face; then refit on the box points near that plane.
    pixels = np.argwhere(ok.reshape(v1 - v0 + 1, u1 - u0 + 1)) + np.array([v0, u0])
    inner = np.max(np.abs(pixels - np.array([v, u])), axis=1) <= 1
    seed = pts[inner] if inner.sum() >= 5 else pts
    _, _, seed_vectors = fit_plane(seed)
    tolerance = config.plane_tolerance * float(centre_point[2]) / float(view.intrinsics[0, 0])
    near = np.abs((pts - centre_point) @ seed_vectors[:, 0]) <= tolerance
    if near.sum() >= config.min_points:
        pts = pts[near]
    centre, values, vectors = fit_plane(pts)
    normal = vectors[:, 0]
    if normal @ centre_point > 0:  # outward normals face the camera
        normal = -normal
    up = -normal
    major = vectors[:, 2]
    if values[2] < 1.2 * values[1]:  # isotropic: no principal direction, use the camera's x axis
        major = np.array([1.0, 0.0, 0.0])
    forward = major - (major @ up) * up
    if np.linalg.norm(forward) < 1e-6:
        forward = pose_lib.orthonormalize(np.concatenate([centre_point, up, np.zeros(3)]))[pose_lib.FORWARD]
    forward /= np.linalg.norm(forward)
    if forward[0] < 0 or (abs(forward[0]) < 1e-9 and forward[1] < 0):
        forward = -forward
    planarity = 1.0 - values[0] / max(values[1], 1e-12)
    box_pixels = (u1 - u0 + 1) * (v1 - v0 + 1)
    support = len(pts) / max(box_pixels, 1)
    score = float(np.clip(planarity, 0.0, 1.0) * min(1.0, support))
    return SurfaceFrame(centre_point.copy(), up, forward, score, (u, v))


class RotationExpert:
    """Gripper rotations from the depth point cloud around a contact pixel (see the module docstring).

    Args:
        config: the expert's parameters.
    """

    def __init__(self, config: RotationExpertConfig | None = None):
        self.config = config or RotationExpertConfig()

    def best(self, view: RGBDView, u: int, v: int) -> SurfaceFrame | None:
        """The whole-box fit at ``(u, v)`` (snapped to the nearest valid pixel), or ``None``."""
        u, v = view.nearest_valid(u, v)
        return surface_frame(view, u, v, self.config.half_box(view.width), self.config)

    def propose(self, view: RGBDView, u: int, v: int, n: int) -> list[SurfaceFrame]:
        """Up to ``n`` rotations at pixel ``(u, v)``, best first (empty when no patch can be fitted)."""
        if n <= 0 or not view.valid.any():
            return []
        u, v = view.nearest_valid(u, v)
        half = self.config.half_box(view.width)
        windows = [
            None,
            (u - half, u, v - half, v + half),
            (u, u + half, v - half, v + half),
            (u - half, u + half, v - half, v),
            (u - half, u + half, v, v + half),
        ]
        fits = [surface_frame(view, u, v, half, self.config, win) for win in windows]
        frames = [f for f in fits if f is not None]
        if not frames:
            return []
        whole = frames[0] if fits[0] is not None else None
        ranked = sorted(frames[1:] if whole else frames, key=lambda f: -f.score)
        ordered = ([whole] if whole else []) + ranked
        ordered = ordered + [f.turned() for f in ordered]
        out: list[SurfaceFrame] = []
        cos_tol = np.cos(np.radians(self.config.dedupe_deg))
        for f in ordered:
            if any(f.up @ g.up >= cos_tol and f.forward @ g.forward >= cos_tol for g in out):
                continue
            out.append(f)
            if len(out) >= n:
                break
        return out
