"""Render one RGB-D picture of a small SAPIEN scene: the set-up check of the main job and the tests.

The camera is placed by the benchmark protocol (upper hemisphere, azimuth in [-45°, 45°] about the object's
front, elevation in [30°, 60°], 4.5–5.5 units away, facing the object) and returns the same geometry as the
env: RGB uint8, depth float32 in metres along the OpenCV z axis, 3×3 intrinsics and 3×4 world→camera
extrinsics in the OpenCV convention.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass
class RGBD:
    """One rendered view.

    Attributes:
        rgb: ``(H, W, 3)`` uint8.
        depth: ``(H, W, 1)`` float32, metres along the camera's z axis; 0 where nothing was hit.
        intrinsics: ``(3, 3)`` float32 pinhole matrix.
        extrinsics: ``(3, 4)`` float32 world→camera ``[R | t]`` (OpenCV: x right, y down, z forward).
    """

    rgb: NDArray[np.uint8]
    depth: NDArray[np.float32]
    intrinsics: NDArray[np.float32]
    extrinsics: NDArray[np.float32]


def look_at_pose(eye: NDArray[np.float64], target: NDArray[np.float64]) -> sapien.Pose:  # noqa: F821
    """The SAPIEN pose (x forward, y left, z up) of a camera at ``eye`` looking at ``target``, z-up world."""
    import sapien
    from transforms3d.quaternions import mat2quat

    forward = target - eye
    forward = forward / np.linalg.norm(forward)
    left = np.cross([0.0, 0.0, 1.0], forward)
    left = left / np.linalg.norm(left)
    up = np.cross(forward, left)
    return sapien.Pose(eye, mat2quat(np.stack([forward, left, up], axis=1)))


def protocol_camera_position(rng: np.random.Generator, scale: float = 1.0) -> NDArray[np.float64]:
    """A camera position per the benchmark protocol, for an object facing +x (its front) at the origin."""
    distance = rng.uniform(4.5, 5.5) * scale
    azimuth = np.radians(rng.uniform(-45.0, 45.0))
    elevation = np.radians(rng.uniform(30.0, 60.0))
    return distance * np.array(
        [np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation)]
    )


def read_rgbd(camera: sapien.render.RenderCameraComponent) -> RGBD:  # noqa: F821
    """Reads RGB, OpenCV-z depth and the camera matrices from a SAPIEN camera after ``take_picture()``."""
    rgba = camera.get_picture("Color")
    rgb = (np.clip(rgba[..., :3], 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
    position = camera.get_picture("Position")  # OpenGL camera frame: depth = -z; w = 1 on geometry
    depth = np.where(position[..., 3] < 1.0, -position[..., 2], 0.0).astype(np.float32)[..., None]
    return RGBD(
        rgb=rgb,
        depth=depth,
        intrinsics=np.asarray(camera.get_intrinsic_matrix(), dtype=np.float32),
        extrinsics=np.asarray(camera.get_extrinsic_matrix(), dtype=np.float32),
    )


def render_demo_scene(image_size: int = 224, seed: int = 0) -> RGBD:
    """Renders a cabinet-like object of boxes (a body and a drawer with a handle) from a protocol camera.

    Raises:
        lerobot_scvla.render.device.NoRenderDeviceError: when SAPIEN finds no Vulkan device.
    """
    import sapien

    from lerobot_scvla.render.device import check_render_available

    rng = np.random.default_rng(seed)
    try:
        scene = sapien.Scene()
    except RuntimeError as exc:
        raise check_render_available(exc) from exc
    scene.set_ambient_light([0.3, 0.3, 0.3])
    scene.add_directional_light([-1.0, -0.5, -1.0], [0.9, 0.9, 0.9], shadow=False)
    scene.add_point_light([3.0, 2.0, 3.0], [2.0, 2.0, 2.0])

    def box(half: list[float], pos: list[float], colour: list[float]) -> None:
        b = scene.create_actor_builder()
        b.add_box_visual(half_size=half, material=sapien.render.RenderMaterial(base_color=[*colour, 1.0]))
        b.add_box_collision(half_size=half)
        actor = b.build_static()
        actor.set_pose(sapien.Pose(pos))

    box([0.5, 0.6, 0.5], [0.0, 0.0, 0.5], [0.55, 0.4, 0.25])  # body
    box([0.03, 0.55, 0.2], [0.53, 0.0, 0.7], [0.7, 0.55, 0.35])  # drawer front
    box([0.03, 0.15, 0.03], [0.59, 0.0, 0.7], [0.15, 0.15, 0.15])  # handle
    box([3.0, 3.0, 0.01], [0.0, 0.0, -0.01], [0.85, 0.85, 0.85])  # floor

    camera = scene.add_camera("front", image_size, image_size, np.radians(35.0), 0.1, 20.0)
    camera.set_local_pose(look_at_pose(protocol_camera_position(rng, scale=0.6), np.array([0.0, 0.0, 0.5])))
    scene.update_render()
    camera.take_picture()
    return read_rgbd(camera)


def rgbd_to_png_array(view: RGBD) -> NDArray[np.uint8]:
    """RGB and a grey-scale depth side by side, as one ``(H, 2W, 3)`` uint8 image (near = bright)."""
    d = view.depth[..., 0]
    hit = d > 0
    grey = np.zeros_like(d)
    if hit.any():
        lo, hi = float(d[hit].min()), float(d[hit].max())
        grey[hit] = 1.0 - (d[hit] - lo) / max(hi - lo, 1e-6) * 0.8
    depth_rgb = np.repeat((grey * 255).astype(np.uint8)[..., None], 3, axis=-1)
    return np.concatenate([view.rgb, depth_rgb], axis=1)
