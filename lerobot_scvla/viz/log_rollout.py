"""Rollout-log records → a per-attempt timeline (images regenerated from the scene key).

The rollout log holds no images by contract: the env's records name the scene (category, split, seed, index)
and each attempt's executed pose. :func:`rollout_view` loads that scene in the SAPIEN world, renders the
initial view (front, depth, camera) and, for each attempt, re-executes the logged pose from the initial state
and renders its end state. A re-execution that disagrees with the logged outcome is flagged in the notes
(simulation is deterministic, so it means the log and the simulator no longer match).

Without a render device (``render=False``) the geometry still comes back: depth by ray casting the scene's
primitives, the affordance region, and each pose's contact, with no RGB images.

:func:`log_rollout` then puts one attempt per step of the ``attempt`` timeline: the end state, the pose's
arrows in 3-D and on the images, the expert candidates, the prompts and answers, and the curves.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr
from numpy.typing import NDArray

from lerobot_scvla.camera import DEFAULT_IMAGE_SIZE
from lerobot_scvla.rollout_log import (
    EnvAttemptRecord,
    JoinedAttempt,
    PolicyAttemptRecord,
    join_records,
    read_records,
)
from lerobot_scvla.scenes import PROCEDURAL, SceneKey
from lerobot_scvla.viz import entities, paths
from lerobot_scvla.viz.geometry import drawable
from lerobot_scvla.viz.views import AttemptView, CameraFrame, Candidates, EpisodeView

logger = logging.getLogger(__name__)


class RolloutLogError(ValueError):
    """The rollout log lacks the scene asked for, or names it ambiguously."""


@dataclass(frozen=True)
class EpisodeSummary:
    """One episode of an env rollout log.

    Attributes:
        category: the scene's category.
        scene_index: the scene's index.
        attempts: attempts executed (the stop action not counted).
        success: whether an attempt succeeded.
        causes: each failed attempt's cause, in order.
    """

    category: str
    scene_index: int
    attempts: int
    success: bool
    causes: tuple[str, ...]

    @property
    def corrected(self) -> bool:
        """Succeeded after at least one failure (the slow system's story)."""
        return self.success and self.attempts > 1


def list_episodes(env_log: str | Path) -> list[EpisodeSummary]:
    """The episodes of an env rollout log, by (category, scene index); the last evaluation of a scene wins."""
    by_key: dict[tuple[str, int], dict[int, EnvAttemptRecord]] = {}
    for r in read_records(env_log):
        if isinstance(r, EnvAttemptRecord):
            by_key.setdefault((r.category, r.scene_index), {})[r.attempt] = r
    out = []
    for (cat, idx), recs in sorted(by_key.items()):
        done = [recs[k] for k in sorted(recs) if not recs[k].stopped]
        out.append(
            EpisodeSummary(
                cat,
                idx,
                len(done),
                any(r.success for r in done),
                tuple(r.cause for r in done if not r.success),
            )
        )
    return out


def pick_episode(env_log: str | Path) -> EpisodeSummary:
    """An episode worth showing: a corrected success first, then a failure, then any.

    Raises:
        RolloutLogError: the log has no env record.
    """
    episodes = list_episodes(env_log)
    if not episodes:
        raise RolloutLogError(f"{env_log} has no env record.")
    for wanted in (lambda e: e.corrected, lambda e: not e.success, lambda e: True):
        for e in episodes:
            if wanted(e):
                return e
    return episodes[0]  # pragma: no cover


def select_attempts(
    env_log: str | Path,
    policy_log: str | Path | None,
    scene_index: int,
    category: str | None = None,
) -> tuple[list[JoinedAttempt], list[str]]:
    """The joined attempts of one episode, and notes about what was ambiguous.

    Env records are filtered by scene index (and category); policy records carry no category, so in a log
    of several categories a policy record of the same scene index is joined only when one category is left.

    Raises:
        RolloutLogError: no env record for the scene, or several categories and none chosen.
    """
    env = [
        r for r in read_records(env_log) if isinstance(r, EnvAttemptRecord) and r.scene_index == scene_index
    ]
    if not env:
        raise RolloutLogError(f"{env_log} has no env record of scene index {scene_index}.")
    cats = sorted({r.category for r in env})
    notes: list[str] = []
    if category is None:
        if len(cats) > 1:
            raise RolloutLogError(
                f"{env_log} has scene index {scene_index} in several categories {cats}: pass --category."
            )
        category = cats[0]
    env = [r for r in env if r.category == category]
    if not env:
        raise RolloutLogError(f"{env_log} has no record of scene {scene_index} in category {category!r}.")
    records: list[EnvAttemptRecord | PolicyAttemptRecord] = list(env)
    if policy_log is not None:
        pol = [
            r
            for r in read_records(policy_log)
            if isinstance(r, PolicyAttemptRecord)
            and r.scene_index == scene_index
            and r.category in ("", category)  # records before the category was logged have ""
        ]
        if len(cats) > 1 and any(not r.category for r in pol):
            notes.append(
                f"the log holds scene {scene_index} of {len(cats)} categories and policy records carry no "
                "category: the policy's half may belong to another category's episode"
            )
        records += pol
    return join_records(records), notes


def _attempt_view(j: JoinedAttempt) -> AttemptView:
    e, p = j.env, j.policy
    pose = np.asarray(e.pose if e is not None else (p.pose if p is not None else []), dtype=np.float64)
    if pose.shape != (9,):
        pose = np.zeros(9)
    system = p.system if p is not None else ("stop" if e is not None and e.stopped else "other")
    candidates = []
    if p is not None:
        for call in p.expert_calls:
            poses = np.asarray(call.candidates, dtype=np.float64).reshape(-1, 9)
            if poses.size:
                scores = np.asarray(call.scores, dtype=np.float64)
                candidates.append(Candidates(poses, scores, call.expert, call.answered_by))
    stopped = bool(e.stopped) if e is not None else system == "stop"
    return AttemptView(
        index=j.attempt,
        pose=pose,
        system=system,
        success=None if e is None else bool(e.success),
        cause="none" if e is None else e.cause,
        displacement=None if e is None else float(e.displacement),
        stopped=stopped,
        label=f"attempt {j.attempt}",
        prompts=dict(p.prompts) if p is not None else {},
        answers=dict(p.answers) if p is not None else {},
        candidates=candidates,
        seconds=None if p is None else float(p.seconds),
        notes=[] if e is not None else ["no env record: the env did not log this attempt"],
    )


def _assets_kw(assets: str, split_file: str = "") -> dict[str, str]:
    """The scene-source keywords for a PartNet-Mobility folder (and its split file); none for procedural."""
    return {} if assets == PROCEDURAL else {"assets": assets, "split_file": split_file}


def _raycast_depth(spec) -> NDArray[np.float32]:
    """Depth along the camera z axis by ray casting the object and the floor (no render device needed)."""
    from lerobot_scvla.sim.labels import scene_raycast

    cam = spec.camera
    dirs, origin = cam.pixel_rays()
    hits = scene_raycast(spec, origin, dirs.reshape(-1, 3))
    z_axis = cam.rotation[2]
    depth = np.where(np.isfinite(hits.distance), hits.distance * (dirs.reshape(-1, 3) @ z_axis), 0.0)
    return depth.reshape(cam.height, cam.width).astype(np.float32)


def rollout_view(
    env_log: str | Path,
    policy_log: str | Path | None,
    scene_index: int,
    *,
    category: str | None = None,
    image_size: int = DEFAULT_IMAGE_SIZE,
    render: bool = True,
    heatmaps: Mapping[int, NDArray[np.floating]] | None = None,
    assets: str = PROCEDURAL,
    split_file: str = "",
) -> EpisodeView:
    """One evaluated episode of a rollout log, with its images regenerated.

    Args:
        env_log: the env's rollout log (``--env.rollout_log``).
        policy_log: the policy's rollout log (``--policy.rollout_log``), or ``None``.
        scene_index: the episode's scene index (``lerobot-eval --seed`` + episode number).
        category: the category, when the log holds several with this scene index.
        image_size: the size to render at (the env's ``--env.image_size``; not in the log).
        render: render RGB with the SAPIEN world (needs a Vulkan device); ``False`` ray casts depth only.
        heatmaps: optional ``(H, W)`` position-expert heat maps by attempt index.
        assets: the env's ``--env.assets`` (``procedural`` or a PartNet-Mobility folder; not in the log).
        split_file: the env's ``--env.split_file`` (not in the log).

    Raises:
        RolloutLogError: see :func:`select_attempts`.
    """
    joined, notes = select_attempts(env_log, policy_log, scene_index, category)
    first = next(j.env for j in joined if j.env is not None)
    key = SceneKey(first.category, first.split, first.seed, first.scene_index)
    attempts = [_attempt_view(j) for j in joined]
    from lerobot_scvla.sim.labels import affordance_mask, label_pose

    if render:
        from lerobot_scvla.sim.world import get_world

        world = get_world(render=True, image_size=image_size)
        spec = world.load(key, **_assets_kw(assets, split_file))
        obs = world.render()
        cam = CameraFrame(
            obs.intrinsics.astype(np.float64),
            obs.extrinsics.astype(np.float64),
            image_size,
            image_size,
            obs.rgb,
            obs.depth[..., 0],
        )
        for a in attempts:
            if a.stopped or not drawable(a.pose):
                continue
            result = world.execute(a.pose, render_end_state=True)
            a.end_state = result.end_state.rgb if result.end_state is not None else None
            a.touch_world = np.asarray(result.contact_world, dtype=np.float64)
            if a.success is not None and bool(result.success) != a.success:
                a.notes.append(
                    f"re-execution {'succeeded' if result.success else 'failed'} "
                    f"(displacement {result.displacement:+.3f}) but the log says "
                    f"{'success' if a.success else 'failure'}"
                )
        world.restore()
    else:
        from lerobot_scvla.sim.spec import make_scene_spec

        spec = make_scene_spec(key, image_size, **_assets_kw(assets, split_file))
        cam = CameraFrame(
            spec.camera.intrinsics.copy(),
            spec.camera.extrinsics.copy(),
            image_size,
            image_size,
            None,
            _raycast_depth(spec),
        )
        for a in attempts:
            if not a.stopped and drawable(a.pose):
                a.touch_world = label_pose(spec, a.pose).contact_world
        notes.append("rendered without a render device: depth by ray casting, no RGB")
    if spec.task and first.task and spec.task != first.task:
        notes.append(f"the regenerated scene's task {spec.task!r} differs from the log's {first.task!r}")
    for a in attempts:
        if heatmaps and a.index in heatmaps:
            a.heatmap = np.asarray(heatmaps[a.index], dtype=np.float64)
    outcome = next((a for a in attempts if a.success), None)
    facts = {
        "scene": f"{key.category} / {key.split} / seed {key.seed} / index {key.index}",
        "attempts": str(len([a for a in attempts if not a.stopped])),
        "result": f"success at attempt {outcome.index}" if outcome else "no success",
    }
    return EpisodeView(
        kind="rollout",
        title=f"rollout · {key.category} scene {key.index} ({key.split})",
        task=first.task or spec.task,
        camera=cam,
        attempts=attempts,
        affordance=affordance_mask(spec),
        heatmap=None,
        scene=key,
        facts=facts,
        notes=notes,
    )


def log_rollout(rec: rr.RecordingStream, view: EpisodeView) -> None:
    """Logs a rollout view: the scene statically, then one step of the ``attempt`` timeline per attempt."""
    entities.log_world(rec)
    entities.log_curve_styles(rec)
    cam = view.camera
    entities.log_camera(rec, cam, static=True)
    if view.affordance is not None:
        entities.log_affordance(rec, cam, view.affordance, static=True)
    entities.log_summary(rec, view, static=True)
    for a in view.attempts:
        rec.set_time(paths.ATTEMPT_TIMELINE, sequence=a.index)
        entities.log_end_state(rec, a.end_state)
        name = paths.pose_name(a.index)
        entities.log_pose_3d(rec, name, a, cam)
        entities.log_pose_2d(rec, paths.pose_2d(name), a, cam)
        if not entities.log_pose_2d(rec, paths.END_STATE_POSE, a, cam):
            rec.log(paths.END_STATE_POSE, rr.Clear(recursive=True))
        if a.candidates:
            entities.log_candidates(rec, a.candidates, cam)
        if a.heatmap is not None:
            entities.log_heatmap(rec, cam, a.heatmap)
        entities.log_attempt_text(rec, a, view.task)
        entities.log_curves(rec, a)
