"""One success or one failure sample from a loaded scene, as schema frames (``lerobot_scvla.schema``).

* **Success** (the Where2Act / ManipLLM way): a contact point sampled on the affordance region (visible
  first), up = −(surface normal) tilted by at most ``sampling.success_up_noise_deg``, forward random and
  orthogonal; kept only if the pull succeeds. One frame: ``attempt.pose == action``, success 1, cause none,
  the end state after the pull, no candidates, ``failure_id = candidate_index = -1``.
* **Failure**, drawn for a target cause:

  - position: a visible object point outside the affordance region (near it, mostly), up within
    ``position_up_noise_deg`` of −normal;
  - rotation: a region contact with up turned ``rotation_error_deg`` away from −normal;
  - both: an off-region point with a rotation error.

  The attempt is executed; it is kept if it fails with the target cause, or with cause ``other`` (kept as it
  occurs). Candidates come from :func:`dataset_builders.candidates.privileged_candidates`; each of the best
  ``corrections_per_failure`` becomes a frame whose ``action`` is a *verified* correction: the candidate
  itself if executing it succeeds, otherwise the nearest verified success around it (region contacts with
  up = −normal and the candidate's forward, tried nearest first). All frames of a failure share its images,
  failed pose, cause, candidates and ``failure_id``.

Every random draw uses ``SceneKey.action_rng(purpose)`` with a purpose naming the sample, its scene move, the
try and the use. Poses are rounded to float32 before they are executed, so stored poses replay exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dataset_builders.candidates import Candidates, privileged_candidates
from dataset_builders.config import BuildDatasetConfig
from dataset_builders.geometry import make_poses, tilt, to_world_points
from dataset_builders.jobs import SUCCESS, SampleJob
from lerobot_scvla import keys, schema
from lerobot_scvla.camera import back_project
from lerobot_scvla.categories import ALL_CATEGORIES
from lerobot_scvla.pose import FORWARD, POINT
from lerobot_scvla.scenes import SPLITS
from lerobot_scvla.schema import CandidateSource, FailureCause
from lerobot_scvla.sim.labels import failure_cause, in_region, sample_contacts_camera
from lerobot_scvla.sim.spec import SceneSpec
from lerobot_scvla.sim.world import AttemptResult, Observation, SapienWorld

CATEGORY_INDEX = {name: i for i, name in enumerate(ALL_CATEGORIES)}


class SampleError(RuntimeError):
    """A sample found no acceptable attempt in any of its scenes."""


@dataclass
class SampleResult:
    """A finished sample.

    Attributes:
        job: what was asked.
        frames: its schema frames (one for a success, ``corrections_per_failure`` for a failure), each with
            ``task``; ready for ``LeRobotDataset.add_frame``.
        scene_index: the scene it came from (after moves).
        cause: the stored cause.
        stats: counters (tries, moves, attempts executed, candidates executed / succeeded, fallbacks).
    """

    job: SampleJob
    frames: list[dict[str, Any]]
    scene_index: int
    cause: FailureCause
    stats: dict[str, int] = field(default_factory=dict)


def _scalar(value: float | int, dtype: type) -> NDArray:
    return np.array([value], dtype=dtype)


def make_frame(
    spec: SceneSpec,
    front: Observation,
    end_state: Observation,
    pose: NDArray[np.float32],
    result: AttemptResult,
    cause: FailureCause,
    action: NDArray[np.float32],
    candidates: Candidates | None = None,
    failure_id: int = -1,
    candidate_index: int = -1,
) -> dict[str, Any]:
    """One schema frame (numpy values of the schema's shapes and dtypes, plus ``task``)."""
    if candidates is None:
        cand = np.zeros(schema.MAX_CANDIDATES * 9, dtype=np.float32)
        scores = np.zeros(schema.MAX_CANDIDATES, dtype=np.float32)
        mask = np.zeros(schema.MAX_CANDIDATES, dtype=np.int64)
        source = CandidateSource.NONE
    else:
        cand, scores, mask = candidates.padded(schema.MAX_CANDIDATES)
        cand = cand.reshape(-1)
        source = candidates.source
    return {
        keys.FRONT: front.rgb,
        keys.END_STATE: end_state.rgb,
        keys.DEPTH: front.depth.astype(np.float32),
        keys.INTRINSICS: front.intrinsics.astype(np.float32).reshape(-1),
        keys.EXTRINSICS: front.extrinsics.astype(np.float32).reshape(-1),
        keys.ATTEMPT_POSE: np.asarray(pose, dtype=np.float32),
        keys.ATTEMPT_SUCCESS: _scalar(int(result.success), np.int64),
        keys.ATTEMPT_CAUSE: _scalar(int(cause), np.int64),
        keys.CANDIDATES: cand,
        keys.CANDIDATE_SCORES: scores,
        keys.CANDIDATE_MASK: mask,
        keys.CANDIDATE_SOURCE: _scalar(int(source), np.int64),
        keys.ACTION: np.asarray(action, dtype=np.float32),
        keys.FAILURE_ID: _scalar(failure_id, np.int64),
        keys.CANDIDATE_INDEX: _scalar(candidate_index, np.int64),
        keys.SCENE_INDEX: _scalar(spec.key.index, np.int64),
        keys.SCENE_CATEGORY: _scalar(CATEGORY_INDEX[spec.key.category], np.int64),
        keys.SCENE_SPLIT: _scalar(SPLITS.index(spec.key.split), np.int64),
        keys.SCENE_SEED: _scalar(spec.key.seed, np.int64),
        keys.DISPLACEMENT: _scalar(result.displacement, np.float32),
        "task": spec.task,
    }


def execute(world: SapienWorld, pose: NDArray[np.float32], render_end_state: bool = False) -> AttemptResult:
    """Executes a float32 pose exactly as stored (the replay executes the same numbers)."""
    return world.execute(np.asarray(pose, dtype=np.float32).astype(np.float64), render_end_state)


# ------------------------------------------------------------------------------------------------ success
def success_attempt(
    world: SapienWorld, spec: SceneSpec, job: SampleJob, move: int, attempt: int, cfg: BuildDatasetConfig
) -> tuple[NDArray[np.float32], AttemptResult] | None:
    """One Where2Act-style try: the pose and its result if it succeeded, else ``None``."""
    rng = spec.key.action_rng(job.purpose(move, attempt))
    points, normals = sample_contacts_camera(spec, rng, 1)
    angle = rng.uniform(0.0, cfg.sampling.success_up_noise_deg)
    up = tilt(-normals, angle, rng)
    pose = make_poses(points, up, None, rng)[0]
    result = execute(world, pose, render_end_state=True)
    return (pose, result) if result.success else None


# ------------------------------------------------------------------------------------------------ failure
def off_region_points(
    spec: SceneSpec, obs: Observation, rng: np.random.Generator, n: int, near_sigma: float
) -> NDArray[np.float64] | None:
    """``n`` visible object points (camera frame) outside the affordance region, mostly near it.

    Uses the privileged segmentation of the render; ``None`` when the object has no such pixel.
    """
    from scipy.ndimage import distance_transform_edt

    from lerobot_scvla.sim.world import GRIPPER_LINK, NO_LINK

    seg = obs.segmentation
    depth = obs.depth[..., 0]
    points = back_project(depth, obs.intrinsics)
    obj = (depth > 0) & (seg != NO_LINK) & (seg != GRIPPER_LINK)
    region = np.zeros_like(obj)
    target = obj & (seg == spec.target)
    if target.any():
        region[target] = in_region(spec, to_world_points(spec, points[target]))
    outside = obj & ~region
    if not outside.any():
        return None
    if region.any():
        dist = distance_transform_edt(~region)
        sigma = max(near_sigma * max(seg.shape), 1.0)
        weight = np.exp(-0.5 * (dist / sigma) ** 2) + 1e-6
    else:
        weight = np.ones(seg.shape)
    w = np.where(outside, weight, 0.0).ravel()
    pick = rng.choice(w.size, size=n, p=w / w.sum())
    return points.reshape(-1, 3)[pick]


def failure_attempt(
    world: SapienWorld,
    spec: SceneSpec,
    front: Observation,
    job: SampleJob,
    move: int,
    attempt: int,
    cfg: BuildDatasetConfig,
) -> tuple[NDArray[np.float32], AttemptResult, FailureCause] | None:
    """One try at a failure of ``job.target_cause``: pose, result and cause if kept, else ``None``."""
    rng = spec.key.action_rng(job.purpose(move, attempt))
    s = cfg.sampling
    target = job.target_cause
    normal = spec.target_normal_camera()
    if target in (FailureCause.POSITION, FailureCause.BOTH):
        points = off_region_points(spec, front, rng, 1, s.near_sigma)
        if points is None:
            return None
    else:
        points, _ = sample_contacts_camera(spec, rng, 1)
    if target == FailureCause.POSITION:
        angle = rng.uniform(0.0, s.position_up_noise_deg)
    else:
        angle = rng.uniform(*s.rotation_error_deg)
    up = tilt(-normal[None], angle, rng)
    pose = make_poses(points, up, None, rng)[0]
    result = execute(world, pose, render_end_state=True)
    if result.success:
        return None
    cause = failure_cause(spec, pose.astype(np.float64), False)
    if cause not in (target, FailureCause.OTHER):
        return None
    return pose, result, cause


def verified_correction(
    world: SapienWorld, spec: SceneSpec, candidate: NDArray[np.float32], rng: np.random.Generator, tries: int
) -> tuple[NDArray[np.float32] | None, int]:
    """A verified successful pose for ``candidate``: itself if it succeeds, else the nearest success near it.

    The fallbacks are region contacts with up = −normal and the candidate's forward, executed nearest to the
    candidate's point first, until one succeeds.

    Returns:
        ``(pose or None, attempts executed)``.
    """
    if execute(world, candidate).success:
        return candidate, 1
    points, _ = sample_contacts_camera(spec, rng, tries)
    order = np.argsort(np.linalg.norm(points - candidate[POINT], axis=1), kind="stable")
    normal = spec.target_normal_camera()
    poses = make_poses(points[order], np.repeat(-normal[None], tries, axis=0), candidate[None, FORWARD], rng)
    for i, pose in enumerate(poses):
        if execute(world, pose).success:
            return pose, 2 + i
    return None, 1 + tries


def make_failure_frames(
    world: SapienWorld,
    spec: SceneSpec,
    front: Observation,
    job: SampleJob,
    move: int,
    attempt: int,
    pose: NDArray[np.float32],
    result: AttemptResult,
    cause: FailureCause,
    cfg: BuildDatasetConfig,
    stats: dict[str, int],
) -> list[dict[str, Any]] | None:
    """The correction frames of a kept failure, or ``None`` if a candidate found no verified correction."""
    end_state = result.end_state
    assert end_state is not None
    cand_rng = spec.key.action_rng(job.purpose(move, attempt, "candidates"))
    candidates = privileged_candidates(spec, pose, cause, cand_rng, cfg.candidates)
    frames = []
    for k in range(cfg.corrections_per_failure):
        fb_rng = spec.key.action_rng(job.purpose(move, attempt, f"correction{k}"))
        action, executed = verified_correction(
            world, spec, candidates.poses[k], fb_rng, cfg.candidates.fallback_tries
        )
        stats["attempts"] += executed
        stats["candidates_executed"] += 1
        stats["candidates_succeeded"] += int(executed == 1 and action is not None)
        stats["fallbacks"] += int(executed > 1)
        if action is None:
            return None
        frames.append(
            make_frame(spec, front, end_state, pose, result, cause, action, candidates, job.ordinal, k)
        )
    return frames


# --------------------------------------------------------------------------------------------------- both
def make_sample(world: SapienWorld, job: SampleJob, cfg: BuildDatasetConfig) -> SampleResult:
    """Makes sample ``job`` in ``world`` (a render world of ``cfg.image_size``).

    Tries ``sampling.max_tries`` attempts in the sample's scene, then moves to its next scene slot, up to
    ``sampling.max_scene_moves`` times.

    Raises:
        SampleError: when no scene gave an acceptable attempt.
    """
    stats = {"tries": 0, "moves": 0, "attempts": 0, "candidates_executed": 0}
    stats.update({"candidates_succeeded": 0, "fallbacks": 0, "rejected_corrections": 0})
    for move in range(cfg.sampling.max_scene_moves + 1):
        spec = world.load(job.scene_key(move), assets=cfg.assets, split_file=cfg.split_file)
        front = world.render()
        stats["moves"] = move
        for attempt in range(cfg.sampling.max_tries):
            stats["tries"] += 1
            stats["attempts"] += 1
            if job.kind == SUCCESS:
                found = success_attempt(world, spec, job, move, attempt, cfg)
                if found is None:
                    continue
                pose, result = found
                assert result.end_state is not None
                frame = make_frame(spec, front, result.end_state, pose, result, FailureCause.NONE, pose)
                return SampleResult(job, [frame], spec.key.index, FailureCause.NONE, stats)
            kept = failure_attempt(world, spec, front, job, move, attempt, cfg)
            if kept is None:
                continue
            pose, result, cause = kept
            frames = make_failure_frames(
                world, spec, front, job, move, attempt, pose, result, cause, cfg, stats
            )
            if frames is None:
                stats["rejected_corrections"] += 1
                continue
            return SampleResult(job, frames, spec.key.index, cause, stats)
    raise SampleError(
        f"Sample {job.g} ({job.kind}, {job.category}, target {job.target_cause.word}) found no acceptable "
        f"attempt in {cfg.sampling.max_scene_moves + 1} scenes x {cfg.sampling.max_tries} tries; raise "
        "--sampling.max_tries or check the category's generator."
    )
