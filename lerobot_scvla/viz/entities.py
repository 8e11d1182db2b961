"""Rerun entities of a scene: camera, images, point cloud, affordance, poses, candidates, heat map, text.

Every function logs to an explicit :class:`rerun.RecordingStream`, at the paths of
:mod:`lerobot_scvla.viz.paths` and the stream's current time (``static=True`` logs timeless data). 3-D
entities are in the world frame.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import rerun as rr
from numpy.typing import NDArray

from lerobot_scvla.sim.suction import DEFAULT_SUCTION
from lerobot_scvla.viz import paths, style
from lerobot_scvla.viz.geometry import (
    cam_points_to_world,
    camera_in_world,
    depth_to_points,
    drawable,
    image_arrows,
    subsample,
    world_arrows,
)
from lerobot_scvla.viz.views import AttemptView, CameraFrame, Candidates, EpisodeView

MAX_CLOUD_POINTS = 60_000
AFFORDANCE_CLASS = 1
IMAGE_PLANE_DISTANCE = 1.0


def _radius_px(cam: CameraFrame) -> float:
    return max(0.5, max(cam.width, cam.height) / 160.0)


def log_world(rec: rr.RecordingStream) -> None:
    """The world frame (right-handed, z up) and the affordance class colours (static)."""
    rec.log(paths.WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log(
        paths.AFFORDANCE_2D,
        rr.AnnotationContext([(AFFORDANCE_CLASS, "affordance", (*style.AFFORDANCE, 255))]),
        static=True,
    )


def log_camera(rec: rr.RecordingStream, cam: CameraFrame, *, static: bool = False) -> None:
    """The camera's pose and pinholes, the front image, the depth image and the point cloud."""
    r_wc, t_wc = camera_in_world(cam.extrinsics)
    rec.log(paths.CAMERA, rr.Transform3D(translation=t_wc, mat3x3=r_wc), static=static)
    k = np.asarray(cam.intrinsics, dtype=np.float64).reshape(3, 3)
    for path in (paths.FRONT, paths.END_STATE, paths.DEPTH):
        rec.log(
            path,
            rr.Pinhole(
                image_from_camera=k,
                resolution=[cam.width, cam.height],
                camera_xyz=rr.ViewCoordinates.RDF,
                image_plane_distance=IMAGE_PLANE_DISTANCE,
            ),
            static=static,
        )
    if cam.front is not None:
        rec.log(paths.FRONT, rr.Image(cam.front), static=static)
    if cam.depth is not None:
        depth = np.asarray(cam.depth, dtype=np.float32).reshape(cam.height, cam.width)
        rec.log(paths.DEPTH, rr.DepthImage(depth, meter=1.0, colormap="viridis"), static=static)
        pts, valid = depth_to_points(depth, k)
        world = cam_points_to_world(pts[valid], cam.extrinsics)
        if cam.front is not None and cam.front.shape[:2] == depth.shape:
            colours = np.asarray(cam.front)[valid]
        else:
            colours = np.tile(np.array(style.CLOUD_FALLBACK, dtype=np.uint8), (world.shape[0], 1))
        keep = subsample(world.shape[0], MAX_CLOUD_POINTS)
        rec.log(paths.CLOUD, rr.Points3D(world[keep], colors=colours[keep], radii=0.008), static=static)


def log_end_state(rec: rr.RecordingStream, rgb: NDArray[np.uint8] | None) -> None:
    """The end-state image (RGB after the current attempt); nothing if unknown."""
    if rgb is not None:
        rec.log(paths.END_STATE, rr.Image(rgb))


def _fit(mask: NDArray, cam: CameraFrame) -> NDArray:
    """``mask`` resized (nearest) to the camera's image size."""
    m = np.asarray(mask)
    if m.shape[:2] == (cam.height, cam.width):
        return m
    rows = (np.arange(cam.height) * m.shape[0] / cam.height).astype(int)
    cols = (np.arange(cam.width) * m.shape[1] / cam.width).astype(int)
    return m[rows][:, cols]


def log_affordance(
    rec: rr.RecordingStream, cam: CameraFrame, mask: NDArray[np.bool_], *, static: bool = False
) -> None:
    """The affordance region on the front image (a segmentation overlay) and in 3-D (cloud points on it)."""
    m = _fit(np.asarray(mask, dtype=bool), cam)
    seg = np.where(m, AFFORDANCE_CLASS, 0).astype(np.uint8)
    rec.log(paths.AFFORDANCE_2D, rr.SegmentationImage(seg, opacity=0.45, draw_order=1.0), static=static)
    if cam.depth is not None:
        pts, valid = depth_to_points(cam.depth, cam.intrinsics)
        on = valid & m
        world = cam_points_to_world(pts[on], cam.extrinsics)
        rec.log(
            paths.AFFORDANCE_3D,
            rr.Points3D(world, colors=style.AFFORDANCE, radii=0.012),
            static=static,
        )


def log_heatmap(
    rec: rr.RecordingStream, cam: CameraFrame, heatmap: NDArray[np.floating], *, static: bool = False
) -> None:
    """A position-expert heat map (any ``H×W`` array) as a translucent overlay on the front image."""
    rgba = style.heatmap_rgba(_fit(np.asarray(heatmap, dtype=np.float64), cam))
    rec.log(paths.HEATMAP, rr.Image(rgba, draw_order=2.0), static=static)


def _pose_label(attempt: AttemptView) -> str:
    return f"{attempt.name}: " + style.attempt_caption(
        attempt.system, attempt.outcome, attempt.cause, attempt.displacement
    )


def log_pose_2d(rec: rr.RecordingStream, root: str, attempt: AttemptView, cam: CameraFrame) -> bool:
    """A pose projected on an image: ``<root>/point`` (Points2D) and ``<root>/arrows`` (Arrows2D).

    Returns:
        Whether it was drawn (the contact point is in front of the camera).
    """
    if not drawable(attempt.pose):
        return False
    arr = image_arrows(attempt.pose, cam.intrinsics)
    if not arr.in_front:
        return False
    outcome, system = style.outcome_colour(attempt.outcome), style.system_colour(attempt.system)
    r = _radius_px(cam)
    rec.log(
        f"{root}/point",
        rr.Points2D(
            [arr.point], colors=[outcome], radii=2.0 * r, labels=[_pose_label(attempt)], draw_order=4.0
        ),
    )
    rec.log(
        f"{root}/arrows",
        rr.Arrows2D(
            origins=[arr.point, arr.point],
            vectors=[arr.up, arr.forward],
            colors=[outcome, system],
            radii=r,
            draw_order=3.0,
        ),
    )
    return True


def log_pose_3d(rec: rr.RecordingStream, name: str, attempt: AttemptView, cam: CameraFrame) -> bool:
    """A pose as 3-D arrows at its contact point (``world/poses/<name>/{point,up,forward,touch}``).

    Returns:
        Whether it was drawn (not the stop pose).
    """
    if not drawable(attempt.pose):
        return False
    arr = world_arrows(attempt.pose, cam.extrinsics)
    outcome, system = style.outcome_colour(attempt.outcome), style.system_colour(attempt.system)
    root = paths.pose_3d(name)
    rec.log(
        f"{root}/point", rr.Points3D([arr.point], colors=[outcome], radii=0.03, labels=[_pose_label(attempt)])
    )
    rec.log(f"{root}/up", rr.Arrows3D(origins=[arr.point], vectors=[arr.up], colors=[outcome], radii=0.012))
    rec.log(
        f"{root}/forward",
        rr.Arrows3D(origins=[arr.point], vectors=[arr.forward], colors=[system], radii=0.008),
    )
    if attempt.touch_world is not None and np.all(np.isfinite(attempt.touch_world)):
        rec.log(
            f"{root}/touch",
            rr.Points3D([attempt.touch_world], colors=[(255, 255, 255)], radii=0.02, labels=["touched"]),
        )
    return True


def log_candidates(rec: rr.RecordingStream, candidates: Sequence[Candidates], cam: CameraFrame) -> None:
    """Candidate poses: 3-D up arrows (``world/candidates/<source>``) and 2-D points, labelled with scores."""
    for c in candidates:
        poses = np.asarray(c.poses, dtype=np.float64).reshape(-1, 9)
        keep = [i for i in range(poses.shape[0]) if drawable(poses[i])]
        if not keep:
            continue
        scores = np.asarray(c.scores, dtype=np.float64).reshape(-1)
        scores = scores[keep] if scores.shape[0] == poses.shape[0] else np.zeros(len(keep))
        poses = poses[keep]
        colours = style.score_colours(scores)
        labels = [f"{c.source} #{i}: {s:.2f}" for i, s in enumerate(scores)]
        arrows = [world_arrows(p, cam.extrinsics, length=0.15) for p in poses]
        name = _safe(c.source)
        rec.log(
            f"{paths.CANDIDATES}/{name}",
            rr.Arrows3D(
                origins=[a.point for a in arrows],
                vectors=[a.up for a in arrows],
                colors=colours,
                radii=0.008,
                labels=labels,
            ),
        )
        pix, ok = [], []
        for i, p in enumerate(poses):
            ia = image_arrows(p, cam.intrinsics)
            if ia.in_front:
                pix.append(ia.point)
                ok.append(i)
        if pix:
            rec.log(
                f"{paths.FRONT_CANDIDATES}/{name}",
                rr.Points2D(
                    pix,
                    colors=colours[ok],
                    radii=1.5 * _radius_px(cam),
                    labels=[labels[i] for i in ok],
                    draw_order=3.5,
                ),
            )


def _safe(name: str) -> str:
    """An entity-path part: letters, digits, ``_`` and ``-``."""
    out = "".join(ch if ch.isalnum() or ch in "_-" else "_" for ch in name.strip())
    return out or "expert"


# ----------------------------------------------------------------------------------------------- text
def _fmt(values: Sequence[float] | NDArray) -> str:
    return "[" + ", ".join(f"{float(v):+.3f}" for v in values) + "]"


def pose_markdown(pose: NDArray[np.float64] | None) -> str:
    """A pose as ``p=[..], up=[..], forward=[..]`` (camera frame), or ``stop``."""
    if pose is None or not drawable(pose):
        return "stop (no pose executed)"
    p = np.asarray(pose, dtype=np.float64)
    return f"p={_fmt(p[0:3])}, up={_fmt(p[3:6])}, forward={_fmt(p[6:9])}"


def attempt_markdown(attempt: AttemptView, task: str = "") -> str:
    """The per-attempt text document: outcome, pose, prompts and answers, expert calls, notes."""
    head = f"## {attempt.name} — {attempt.system} system — {attempt.outcome}"
    if attempt.outcome == "failure" and attempt.cause not in ("", "none"):
        head += f" (cause: **{attempt.cause}**)"
    lines = [head, ""]
    if task:
        lines += [f"**Task:** {task}", ""]
    lines.append(f"- **Pose** (camera frame): {pose_markdown(attempt.pose)}")
    if attempt.displacement is not None:
        lines.append(f"- **Joint displacement:** {attempt.displacement:+.3f} (success above 0.1)")
    if attempt.seconds is not None:
        lines.append(f"- **Policy time:** {attempt.seconds:.3f} s")
    if attempt.prompts or attempt.answers:
        lines += ["", "### Prompts and answers"]
        for family in list(dict.fromkeys([*attempt.prompts, *attempt.answers])):
            lines += ["", f"**{family}**", ""]
            if family in attempt.prompts:
                lines.append("> " + attempt.prompts[family].replace("\n", "\n> "))
            if family in attempt.answers:
                lines += ["", f"→ `{attempt.answers[family]}`"]
    if attempt.candidates:
        lines += ["", "### Expert candidates"]
        for c in attempt.candidates:
            scores = ", ".join(f"{float(s):.2f}" for s in np.asarray(c.scores).reshape(-1))
            lines.append(f"- **{c.name}**: {len(c.poses)} candidate(s), scores [{scores}]")
    if attempt.notes:
        lines += ["", "### Notes", *[f"- {n}" for n in attempt.notes]]
    return "\n".join(lines)


def summary_markdown(view: EpisodeView) -> str:
    """The episode-level text document: title, task, facts, each attempt's outcome, notes."""
    lines = [f"# {view.title}", "", f"**Task:** {view.task}", ""]
    lines += [f"- **{k}:** {v}" for k, v in view.facts.items()]
    lines += ["", "| attempt | system | outcome | cause | displacement |", "|---|---|---|---|---|"]
    for a in view.all_poses:
        disp = "" if a.displacement is None else f"{a.displacement:+.3f}"
        lines.append(f"| {a.name} | {a.system} | {a.outcome} | {a.cause} | {disp} |")
    if view.notes:
        lines += ["", "### Notes", *[f"- {n}" for n in view.notes]]
    return "\n".join(lines)


def log_attempt_text(rec: rr.RecordingStream, attempt: AttemptView, task: str = "") -> None:
    """``text/attempt`` (markdown) and one ``log`` line per prompt, answer, expert call and the outcome."""
    rec.log(
        paths.ATTEMPT_TEXT, rr.TextDocument(attempt_markdown(attempt, task), media_type=rr.MediaType.MARKDOWN)
    )
    tag = f"{attempt.name} [{attempt.system}]"
    for family in list(dict.fromkeys([*attempt.prompts, *attempt.answers])):
        if family in attempt.prompts:
            rec.log(paths.LOG, rr.TextLog(f"{tag} prompt {family}: {attempt.prompts[family]}", level="DEBUG"))
        if family in attempt.answers:
            rec.log(paths.LOG, rr.TextLog(f"{tag} answer {family}: {attempt.answers[family]}", level="INFO"))
    for c in attempt.candidates:
        best = float(np.max(c.scores)) if np.size(c.scores) else float("nan")
        rec.log(paths.LOG, rr.TextLog(f"{tag} expert {c.name}: {len(c.poses)} candidate(s), best {best:.2f}"))
    level = {"success": "INFO", "failure": "WARN"}.get(attempt.outcome, "INFO")
    outcome = style.attempt_caption(attempt.system, attempt.outcome, attempt.cause, attempt.displacement)
    rec.log(paths.LOG, rr.TextLog(f"{tag} {outcome}", level=level))
    for note in attempt.notes:
        rec.log(paths.LOG, rr.TextLog(f"{tag} {note}", level="ERROR"))


def log_summary(rec: rr.RecordingStream, view: EpisodeView, *, static: bool = False) -> None:
    """``text/summary``: the episode's title, task, facts and outcome table."""
    rec.log(
        paths.SUMMARY,
        rr.TextDocument(summary_markdown(view), media_type=rr.MediaType.MARKDOWN),
        static=static,
    )


def log_curves(rec: rr.RecordingStream, attempt: AttemptView) -> None:
    """``curves/displacement`` (with ``curves/threshold``), ``curves/success``, ``curves/policy_seconds``."""
    if attempt.displacement is not None:
        rec.log(f"{paths.CURVES}/displacement", rr.Scalars([attempt.displacement]))
        rec.log(f"{paths.CURVES}/threshold", rr.Scalars([DEFAULT_SUCTION.success_threshold]))
    if attempt.success is not None:
        rec.log(f"{paths.CURVES}/success", rr.Scalars([float(attempt.success)]))
    if attempt.seconds is not None:
        rec.log(f"{paths.CURVES}/policy_seconds", rr.Scalars([attempt.seconds]))


def log_curve_styles(rec: rr.RecordingStream) -> None:
    """Names and colours of the curves (static)."""
    c = paths.CURVES
    rec.log(f"{c}/displacement", rr.SeriesLines(names=["displacement"], colors=[style.FAST]), static=True)
    rec.log(f"{c}/threshold", rr.SeriesLines(names=["success threshold"], colors=[(0, 0, 0)]), static=True)
    rec.log(f"{c}/success", rr.SeriesPoints(names=["success"], colors=[style.SUCCESS]), static=True)
    rec.log(
        f"{c}/policy_seconds", rr.SeriesLines(names=["policy seconds"], colors=[style.OTHER]), static=True
    )
