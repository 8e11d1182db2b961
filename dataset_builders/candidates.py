"""Expert candidates from privileged labels plus calibrated noise (until the learned experts exist).

The generator imitates what the paper's experts return after a failure of a known cause:

* **position** (Where2Act affordance + a reasoning VLM): contact points drawn on the target's affordance
  region, each moved by Gaussian noise (``position_noise`` × √(region area) per axis); the failed rotation
  (up and forward) is kept, as the position expert only moves the point.
* **rotation** (AnyGrasp in a 5-pixel box around the contact): the failed contact point, jittered inside
  that box (5 px at 224 px, scaled with the image), with up = −normal turned by
  ``|N(0, rotation_noise_deg²)|``; the failed forward, orthogonalized.
* **both** (position first, then rotation seeded with its point): region contacts with position noise, and
  up = −normal with rotation noise.
* **other** (right place and angle, still failed): treated as both (both experts are asked).

Scores imitate the experts' confidences: ``exp(-(z_p² + z_r²) / 2)`` of the normalized noise actually added,
plus ``N(0, score_noise²)``, clipped to [0, 1]; candidates are sorted best first. Every random draw comes from
the ``rng`` the caller takes from ``SceneKey.action_rng`` with a purpose naming the sample, so candidates are
reproducible. The source stored with them is ``CandidateSource.PRIVILEGED_NOISE``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dataset_builders.config import CandidateNoiseConfig
from dataset_builders.geometry import make_poses, region_scale, tilt
from lerobot_scvla.pose import FORWARD, POINT, UP, as_pose
from lerobot_scvla.schema import MAX_CANDIDATES, CandidateSource, FailureCause
from lerobot_scvla.sim.labels import sample_contacts_camera
from lerobot_scvla.sim.spec import SceneSpec

ROTATION_BOX_PX = 5.0
ROTATION_BOX_REFERENCE_PX = 224
"""The rotation expert searches a box 5 pixels wide around the contact point at 224 px (the paper's input);
the box scales with the image, so candidates do not depend on the dataset's resolution."""


@dataclass(frozen=True)
class Candidates:
    """Expert candidates of one failure, best first.

    Attributes:
        poses: ``(n, 9)`` float32 camera-frame poses (orthonormalized).
        scores: ``(n,)`` float32 confidences in [0, 1], descending.
        source: where they came from.
    """

    poses: NDArray[np.float32]
    scores: NDArray[np.float32]
    source: CandidateSource

    def __len__(self) -> int:
        return int(self.poses.shape[0])

    def padded(self, rows: int = MAX_CANDIDATES) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray]:
        """``(candidates (rows, 9), scores (rows,), mask (rows,) int64)`` padded with zeros."""
        n = len(self)
        if n > rows:
            raise ValueError(f"{n} candidates do not fit in {rows} rows.")
        poses = np.zeros((rows, 9), dtype=np.float32)
        scores = np.zeros(rows, dtype=np.float32)
        mask = np.zeros(rows, dtype=np.int64)
        poses[:n], scores[:n], mask[:n] = self.poses, self.scores, 1
        return poses, scores, mask


def _cause_uses(cause: FailureCause) -> tuple[bool, bool]:
    """``(move the point, turn the up direction)`` for a diagnosed cause."""
    if cause == FailureCause.POSITION:
        return True, False
    if cause == FailureCause.ROTATION:
        return False, True
    if cause in (FailureCause.BOTH, FailureCause.OTHER):
        return True, True
    raise ValueError(f"No expert candidates for cause {cause!r} (the attempt succeeded).")


def privileged_candidates(
    spec: SceneSpec,
    failed_pose: ArrayLike,
    cause: FailureCause,
    rng: np.random.Generator,
    cfg: CandidateNoiseConfig,
    n: int | None = None,
) -> Candidates:
    """``n`` (default ``cfg.num_candidates``) noisy privileged candidates for a failure of ``cause``.

    Args:
        spec: the scene.
        failed_pose: the failed pose (camera frame).
        cause: the failure's cause (``NONE`` is an error).
        rng: the random stream (``SceneKey.action_rng`` with a purpose naming the sample).
        cfg: the noise parameters.
        n: how many candidates.
    """
    n = cfg.num_candidates if n is None else n
    failed = as_pose(failed_pose)
    move, turn = _cause_uses(cause)
    normal = spec.target_normal_camera()
    if move:
        points, _ = sample_contacts_camera(spec, rng, n)
        sigma_p = cfg.position_noise * region_scale(spec)
        noise = rng.normal(0.0, 1.0, size=(n, 3)) * sigma_p
        points = points + noise
        z_pos = np.linalg.norm(noise, axis=1) / (sigma_p * np.sqrt(3.0)) if sigma_p > 0 else np.zeros(n)
    else:
        k = spec.camera.intrinsics
        depth = max(float(failed[POINT][2]), 1e-6)
        box_px = ROTATION_BOX_PX * spec.camera.width / ROTATION_BOX_REFERENCE_PX
        jitter = rng.uniform(-0.5, 0.5, size=(n, 2)) * box_px * depth / np.array([k[0, 0], k[1, 1]])
        points = np.repeat(failed[None, POINT], n, axis=0)
        points[:, :2] += jitter
        z_pos = np.zeros(n)
    if turn:
        angles = np.abs(rng.normal(0.0, cfg.rotation_noise_deg, size=n))
        ups = tilt(np.repeat(-normal[None], n, axis=0), angles, rng)
        z_rot = angles / cfg.rotation_noise_deg if cfg.rotation_noise_deg > 0 else np.zeros(n)
    else:
        ups = np.repeat(failed[None, UP], n, axis=0)
        z_rot = np.zeros(n)
    poses = make_poses(points, ups, np.repeat(failed[None, FORWARD], n, axis=0), rng)
    quality = np.exp(-0.5 * (z_pos**2 + z_rot**2))
    scores = np.clip(quality + rng.normal(0.0, cfg.score_noise, size=n), 0.0, 1.0)
    order = np.argsort(-scores, kind="stable")
    return Candidates(poses[order], scores[order].astype(np.float32), CandidateSource.PRIVILEGED_NOISE)
