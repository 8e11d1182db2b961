"""What every expert sees: one RGB-D view with its camera, and nothing else.

:class:`RGBDView` holds the image, the depth map (metres along the camera's z axis, 0 where nothing was hit),
the 3x3 intrinsics and the 3x4 world→camera extrinsics, plus the plain task string. No segmentation, labels
or simulator state can be put in it, so an expert built on it runs on a real RGB-D camera as it is.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from numpy.typing import NDArray

from lerobot_scvla.camera import back_project, normal_map
from lerobot_scvla.experts.support import support_mask
from lerobot_scvla.pose import project_point

if TYPE_CHECKING:
    from lerobot_scvla.experts.base import ExpertObservation


def _rgb_uint8(image: Any) -> NDArray[np.uint8]:
    """``(H, W, 3)`` uint8 from a uint8 HWC array or a float CHW / HWC image in [0, 1]."""
    if isinstance(image, torch.Tensor):
        image = image.detach().cpu().float().numpy()
    arr = np.asarray(image)
    if arr.ndim != 3:
        raise ValueError(f"An RGB image has 3 dimensions; got shape {arr.shape}.")
    if arr.shape[0] == 3 and arr.shape[-1] != 3:
        arr = arr.transpose(1, 2, 0)
    if arr.shape[-1] != 3:
        raise ValueError(f"An RGB image has 3 channels; got shape {arr.shape}.")
    if arr.dtype == np.uint8:
        return np.ascontiguousarray(arr)
    return (np.clip(arr, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def _resize_rgb(rgb: NDArray[np.uint8], height: int, width: int) -> NDArray[np.uint8]:
    t = torch.from_numpy(rgb).permute(2, 0, 1)[None].float()
    out = torch.nn.functional.interpolate(t, size=(height, width), mode="bilinear", align_corners=False)
    return out[0].permute(1, 2, 0).round().clamp(0, 255).to(torch.uint8).numpy()


@dataclass(frozen=True)
class RGBDView:
    """One RGB-D view (the camera geometry follows :mod:`lerobot_scvla.pose`'s OpenCV contract).

    Attributes:
        rgb: ``(H, W, 3)`` uint8, the same resolution as ``depth``.
        depth: ``(H, W)`` float32 metres along the camera's z axis; 0 (or non-finite) where nothing was hit.
        intrinsics: ``(3, 3)`` pinhole matrix of ``depth``.
        extrinsics: ``(3, 4)`` world→camera ``[R | t]``, or ``None`` when unknown.
        task: the plain task, e.g. ``open the drawer``.
    """

    rgb: NDArray[np.uint8]
    depth: NDArray[np.float32]
    intrinsics: NDArray[np.float64]
    extrinsics: NDArray[np.float64] | None = None
    task: str = ""

    @classmethod
    def create(
        cls,
        rgb: Any | None,
        depth: Any,
        intrinsics: Any,
        extrinsics: Any = None,
        task: str = "",
    ) -> RGBDView:
        """Builds a view from arrays or tensors in any of the layouts the datasets and the env use.

        ``rgb`` is uint8 HWC or float CHW/HWC in [0, 1], or ``None`` for a depth-only view (a black image:
        the geometry alone, as the cause prompt's surface fit reads it); ``depth`` is ``(H, W)``,
        ``(H, W, 1)`` or ``(1, H, W)`` in metres; ``intrinsics`` is 9 or 3x3 values and ``extrinsics`` 12
        or 3x4 values (flattened or not). An RGB image of another resolution than the depth map is resized to
        it (depth and intrinsics belong together).

        Raises:
            ValueError: naming the input of a wrong shape.
        """
        if isinstance(depth, torch.Tensor):
            depth = depth.detach().cpu().float().numpy()
        d = np.asarray(depth, dtype=np.float32)
        d = d.reshape(d.shape[-2:]) if d.ndim == 3 and d.shape[0] == 1 else d
        d = d[..., 0] if d.ndim == 3 and d.shape[-1] == 1 else d
        if d.ndim != 2:
            raise ValueError(f"A depth map is (H, W), (H, W, 1) or (1, H, W); got shape {np.shape(depth)}.")
        d = np.where(np.isfinite(d) & (d > 0), d, 0.0).astype(np.float32)
        k = _as_array(intrinsics, (3, 3), "intrinsics")
        ext = None if extrinsics is None else _as_array(extrinsics, (3, 4), "extrinsics")
        image = np.zeros((*d.shape, 3), np.uint8) if rgb is None else _rgb_uint8(rgb)
        if image.shape[:2] != d.shape:
            image = _resize_rgb(image, *d.shape)
        return cls(image, d, k, ext, " ".join(str(task).split()))

    @classmethod
    def from_slow_observation(cls, obs: ExpertObservation, image_role: str = "front") -> RGBDView:
        """The view of a slow-system observation (its ``front`` image: the scene before the attempt).

        Raises:
            ValueError: when the observation lacks depth, intrinsics or the image.
        """
        if obs.depth is None or obs.intrinsics is None:
            raise ValueError(
                "The learned experts need depth and intrinsics (observation.images.depth, "
                "observation.camera.intrinsics); this observation lacks them."
            )
        if image_role not in obs.images:
            raise ValueError(f"The learned experts need the {image_role!r} image; the observation lacks it.")
        return cls.create(obs.images[image_role], obs.depth, obs.intrinsics, obs.extrinsics, obs.task)

    @property
    def height(self) -> int:
        """Rows."""
        return int(self.depth.shape[0])

    @property
    def width(self) -> int:
        """Columns."""
        return int(self.depth.shape[1])

    @cached_property
    def support(self) -> NDArray[np.bool_]:
        """``(H, W)`` pixels on the support plane, floor or table (:mod:`lerobot_scvla.experts.support`)."""
        return support_mask(self.depth, self.intrinsics, self.extrinsics)

    @cached_property
    def valid(self) -> NDArray[np.bool_]:
        """``(H, W)`` pixels on the object: a depth return that is not on the support plane."""
        return (self.depth > 0) & ~self.support

    @cached_property
    def points(self) -> NDArray[np.float64]:
        """``(H, W, 3)`` camera-frame points through the pixel centres (zeros where depth is invalid)."""
        return back_project(self.depth, self.intrinsics)

    @cached_property
    def normals(self) -> NDArray[np.float64]:
        """``(H, W, 3)`` unit outward normals from central differences (zeros where depth is invalid)."""
        n = normal_map(self.points)
        return np.where(self.valid[..., None], n, 0.0)

    def pixel_of(self, point_cam: NDArray[np.floating]) -> tuple[int, int]:
        """The ``(u, v)`` pixel a camera-frame point projects to, clipped into the image."""
        p = np.asarray(point_cam, dtype=np.float64)
        if p[2] <= 1e-9:
            return (self.width - 1) // 2, (self.height - 1) // 2
        uv = np.floor(project_point(p, self.intrinsics))  # pixel (u, v) covers [u, u + 1) x [v, v + 1)
        return int(np.clip(uv[0], 0, self.width - 1)), int(np.clip(uv[1], 0, self.height - 1))

    def nearest_valid(self, u: int, v: int) -> tuple[int, int]:
        """The valid pixel nearest to ``(u, v)`` (itself if valid).

        Raises:
            ValueError: when the depth map has no valid pixel.
        """
        if self.valid[v, u]:
            return u, v
        vs, us = np.nonzero(self.valid)
        if len(us) == 0:
            raise ValueError("The depth map has no valid pixel: nothing in front of the camera.")
        i = int(np.argmin((us - u) ** 2 + (vs - v) ** 2))
        return int(us[i]), int(vs[i])


def _as_array(value: Any, shape: tuple[int, int], name: str) -> NDArray[np.float64]:
    if isinstance(value, torch.Tensor):
        value = value.detach().cpu().double().numpy()
    arr = np.asarray(value, dtype=np.float64)
    if arr.size != shape[0] * shape[1]:
        raise ValueError(f"The {name} have {shape[0] * shape[1]} values {shape}; got shape {arr.shape}.")
    return arr.reshape(shape)
