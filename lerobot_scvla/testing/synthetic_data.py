"""A tiny synthetic SC-VLA dataset (the real schema, made-up scenes) for tests and benchmarks without SAPIEN.

Each scene is a tilted plane (the movable part's front) about 5 units in front of a pinhole camera. The front
image is noise with a bright square at the contact pixel, coloured by the surface normal, so the contact point
and the up direction are learnable from the image (the forward direction is random, as in the paper's data);
the end-state image of a success shows the square moved (the part opened), a failure's shows nothing changed.
Depth is the plane's exact depth (metres), so the depth expert's normals are the plane's.

* success frames: ``attempt.pose == action``, ``attempt.success = 1``;
* failure frames: the attempt pose is the verified pose with a position error (the point slid off along the
  plane), a rotation error (up tilted by 40-70 degrees) or both; one frame per (failure, candidate k), whose
  ``action`` is candidate k (the verified correction), ``failure_id`` and ``candidate_index`` set.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla import keys, schema
from lerobot_scvla import pose as pose_lib
from lerobot_scvla.schema import CandidateSource, FailureCause

TASKS = ("open the drawer", "open the door", "open the lid")


@dataclass(frozen=True)
class SyntheticScene:
    """One made-up scene."""

    intrinsics: NDArray[np.float64]
    normal: NDArray[np.float64]
    depth: NDArray[np.float32]
    pose: NDArray[np.float64]
    pixel: tuple[int, int]
    task: str


def _intrinsics(size: int) -> NDArray[np.float64]:
    f = 1.1 * size
    return np.array([[f, 0.0, (size - 1) / 2], [0.0, f, (size - 1) / 2], [0.0, 0.0, 1.0]])


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return v / np.linalg.norm(v)


def make_scene(rng: np.random.Generator, size: int) -> SyntheticScene:
    """A random plane, contact pixel and verified pose (up = -normal, forward random in the plane)."""
    k = _intrinsics(size)
    normal = _unit(np.array([rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4), -1.0]))  # faces the camera
    d0 = rng.uniform(4.5, 5.5)
    u, v = np.meshgrid(np.arange(size, dtype=np.float64), np.arange(size, dtype=np.float64))
    rays = np.stack([(u - k[0, 2]) / k[0, 0], (v - k[1, 2]) / k[1, 1], np.ones_like(u)], axis=-1)
    # Plane through (0, 0, d0) with normal n: n . (t * ray - p0) = 0.
    p0 = np.array([0.0, 0.0, d0])
    t = (normal @ p0) / (rays @ normal)
    depth = t.astype(np.float32)
    margin = max(4, size // 8)
    pu, pv = (int(x) for x in rng.integers(margin, size - margin, size=2))
    point = rays[pv, pu] * t[pv, pu]
    up = -normal
    fwd = _unit(np.cross(up, _unit(rng.normal(size=3))))
    pose = np.concatenate([point, up, fwd])
    return SyntheticScene(k, normal, depth, pose, (pu, pv), str(rng.choice(TASKS)))


def _images(rng: np.random.Generator, scene: SyntheticScene, size: int, success: bool):
    base = rng.integers(0, 90, size=(size, size, 3), dtype=np.uint8)
    front = base.copy()
    r = max(2, size // 16)
    pu, pv = scene.pixel
    # The square's colour encodes the surface normal (so the up direction is learnable from the image).
    colour = (int(127 + 120 * scene.normal[0]), int(127 + 120 * scene.normal[1]), 250)
    front[max(0, pv - r) : pv + r + 1, max(0, pu - r) : pu + r + 1] = colour
    end = base.copy()
    if success:
        shift = max(3, size // 8)
        qv = min(size - 1, pv + shift)
        end[max(0, qv - r) : qv + r + 1, max(0, pu - r) : pu + r + 1] = (40, 220, 250)
    else:
        end[max(0, pv - r) : pv + r + 1, max(0, pu - r) : pu + r + 1] = colour
    return front, end


def _rotate(vec: NDArray[np.float64], axis: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    axis = _unit(axis)
    return (
        vec * math.cos(angle)
        + np.cross(axis, vec) * math.sin(angle)
        + axis * (axis @ vec) * (1 - math.cos(angle))
    )


def failed_pose(rng: np.random.Generator, scene: SyntheticScene, cause: FailureCause) -> NDArray[np.float64]:
    """The verified pose broken by ``cause``."""
    out = scene.pose.copy()
    if cause in (FailureCause.POSITION, FailureCause.BOTH):
        slide = _unit(np.cross(scene.normal, rng.normal(size=3)))
        out[pose_lib.POINT] = out[pose_lib.POINT] + slide * rng.uniform(0.6, 1.2)
    if cause in (FailureCause.ROTATION, FailureCause.BOTH):
        axis = _unit(np.cross(out[pose_lib.UP], rng.normal(size=3)))
        out[pose_lib.UP] = _rotate(out[pose_lib.UP], axis, math.radians(rng.uniform(40, 70)))
    return pose_lib.orthonormalize(out)


def candidates(rng: np.random.Generator, scene: SyntheticScene, n: int) -> NDArray[np.float64]:
    """``n`` verified correction poses near the scene's pose (privileged labels plus noise)."""
    out = []
    for _ in range(n):
        c = scene.pose.copy()
        c[pose_lib.POINT] += _unit(np.cross(scene.normal, rng.normal(size=3))) * rng.uniform(0.0, 0.1)
        c[pose_lib.UP] = _unit(c[pose_lib.UP] + rng.normal(scale=0.05, size=3))
        out.append(pose_lib.orthonormalize(c))
    return np.asarray(out)


def build_synthetic_dataset(
    root: str | Path,
    repo_id: str = "local/scvla_synthetic",
    image_size: int = 64,
    num_success: int = 24,
    num_failure: int = 12,
    corrections_per_failure: int = 2,
    seed: int = 0,
):
    """Writes a synthetic LeRobotDataset with :func:`lerobot_scvla.schema.dataset_features` and returns it.

    Failures cycle through the causes position, rotation, both and other.

    Args:
        root: the dataset folder (must not exist).
        repo_id: the dataset's repo id.
        image_size: image height and width.
        num_success: success frames.
        num_failure: failures (each gives ``corrections_per_failure`` frames).
        corrections_per_failure: correction frames per failure (<= ``schema.MAX_CANDIDATES``).
        seed: the random seed.
    """
    from lerobot.datasets import LeRobotDataset

    from lerobot_scvla.video_decoding import video_backend

    if not 1 <= corrections_per_failure <= schema.MAX_CANDIDATES:
        raise ValueError(f"corrections_per_failure must be in [1, {schema.MAX_CANDIDATES}].")
    rng = np.random.default_rng(seed)
    features = schema.dataset_features(image_size)
    ds = LeRobotDataset.create(
        repo_id, fps=1, features=features, root=Path(root), use_videos=False, video_backend=video_backend()
    )
    causes = (FailureCause.POSITION, FailureCause.ROTATION, FailureCause.BOTH, FailureCause.OTHER)
    extrinsics = np.hstack([np.eye(3), np.zeros((3, 1))]).astype(np.float32)
    scene_index = 0

    def frame(scene: SyntheticScene, success: bool) -> dict:
        front, end = _images(rng, scene, image_size, success)
        return {
            keys.FRONT: front,
            keys.END_STATE: end,
            keys.DEPTH: scene.depth[..., None],
            keys.INTRINSICS: scene.intrinsics.astype(np.float32).reshape(-1),
            keys.EXTRINSICS: extrinsics.reshape(-1),
            keys.CANDIDATES: np.zeros(schema.MAX_CANDIDATES * 9, np.float32),
            keys.CANDIDATE_SCORES: np.zeros(schema.MAX_CANDIDATES, np.float32),
            keys.CANDIDATE_MASK: np.zeros(schema.MAX_CANDIDATES, np.int64),
            keys.CANDIDATE_SOURCE: np.array([CandidateSource.NONE], np.int64),
            keys.SCENE_INDEX: np.array([scene_index], np.int64),
            keys.SCENE_CATEGORY: np.array([0], np.int64),
            keys.SCENE_SPLIT: np.array([0], np.int64),
            keys.SCENE_SEED: np.array([0], np.int64),
            "task": scene.task,
        }

    for _ in range(num_success):
        scene = make_scene(rng, image_size)
        f = frame(scene, True)
        f.update(
            {
                keys.ATTEMPT_POSE: scene.pose.astype(np.float32),
                keys.ATTEMPT_SUCCESS: np.array([1], np.int64),
                keys.ATTEMPT_CAUSE: np.array([FailureCause.NONE], np.int64),
                keys.ACTION: scene.pose.astype(np.float32),
                keys.FAILURE_ID: np.array([-1], np.int64),
                keys.CANDIDATE_INDEX: np.array([-1], np.int64),
                keys.DISPLACEMENT: np.array([0.2], np.float32),
            }
        )
        ds.add_frame(f)
        ds.save_episode()
        scene_index += 1
    for fid in range(num_failure):
        scene = make_scene(rng, image_size)
        cause = causes[fid % len(causes)]
        bad = failed_pose(rng, scene, cause)
        cands = candidates(rng, scene, corrections_per_failure)
        padded = np.zeros((schema.MAX_CANDIDATES, 9), np.float32)
        padded[: len(cands)] = cands
        mask = np.zeros(schema.MAX_CANDIDATES, np.int64)
        mask[: len(cands)] = 1
        for k in range(corrections_per_failure):
            f = frame(scene, False)
            f.update(
                {
                    keys.ATTEMPT_POSE: bad.astype(np.float32),
                    keys.ATTEMPT_SUCCESS: np.array([0], np.int64),
                    keys.ATTEMPT_CAUSE: np.array([cause], np.int64),
                    keys.CANDIDATES: padded.reshape(-1),
                    keys.CANDIDATE_SCORES: (np.linspace(1.0, 0.5, schema.MAX_CANDIDATES) * mask).astype(
                        np.float32
                    ),
                    keys.CANDIDATE_MASK: mask,
                    keys.CANDIDATE_SOURCE: np.array([CandidateSource.PRIVILEGED_NOISE], np.int64),
                    keys.ACTION: cands[k].astype(np.float32),
                    keys.FAILURE_ID: np.array([fid], np.int64),
                    keys.CANDIDATE_INDEX: np.array([k], np.int64),
                    keys.DISPLACEMENT: np.array([0.0], np.float32),
                }
            )
            ds.add_frame(f)
            ds.save_episode()
        scene_index += 1
    ds.finalize()
    return ds
