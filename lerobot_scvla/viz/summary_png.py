"""A one-picture summary of a sample or a rollout (matplotlib), for the README and people without the viewer.

Top row: the front image with the affordance region, the heat map, the candidates and every attempt's pose
projected (up arrow in the outcome's colour, forward arrow in the system's), the 3-D scene (point cloud and
pose arrows in the world frame) and the depth. Middle row: each attempt's end state with its pose, system,
outcome, cause and displacement. Bottom row: the joint displacement per attempt against the success
threshold, and the prompts and answers per attempt.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.sim.suction import DEFAULT_SUCTION
from lerobot_scvla.viz import style
from lerobot_scvla.viz.geometry import (
    cam_points_to_world,
    camera_in_world,
    depth_to_points,
    drawable,
    image_arrows,
    subsample,
    world_arrows,
)
from lerobot_scvla.viz.views import AttemptView, CameraFrame, EpisodeView

MAX_END_STATES = 5
MAX_TEXT_ROWS = 24
"""Rows of monospace text the prompts panel holds at its size and font."""
MAX_CLOUD_POINTS = 5000
_TEXT_WIDTH = 150


def _figure_backend() -> None:
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "cairo"):
        matplotlib.use("Agg", force=True)


def _draw_pose_2d(ax, attempt: AttemptView, cam: CameraFrame, tag: str, size: float) -> None:
    if not drawable(attempt.pose):
        return
    arr = image_arrows(attempt.pose, cam.intrinsics)
    if not arr.in_front:
        return
    outcome = style.unit(style.outcome_colour(attempt.outcome))
    system = style.unit(style.system_colour(attempt.system))
    (u, v), w = arr.point, max(cam.width, cam.height)
    head = 0.035 * w
    ax.arrow(u, v, *arr.forward, color=system, width=0.006 * w, head_width=head, length_includes_head=True)
    ax.arrow(u, v, *arr.up, color=outcome, width=0.008 * w, head_width=head, length_includes_head=True)
    ax.scatter(
        [u],
        [v],
        s=size,
        c=[outcome],
        marker=style.system_marker(attempt.system),
        edgecolors="white",
        zorder=5,
    )
    if tag:
        ax.annotate(
            tag,
            (u, v),
            xytext=(7, 7),
            textcoords="offset points",
            zorder=7,
            color="white",
            fontsize=9,
            fontweight="bold",
            bbox={"boxstyle": "round,pad=0.15", "fc": outcome, "ec": "none", "alpha": 0.85},
        )


def _overlay_mask(ax, mask: NDArray[np.bool_], rgb: tuple[int, int, int], alpha: float = 0.4) -> None:
    m = np.asarray(mask, dtype=bool)
    over = np.zeros((*m.shape, 4))
    over[m] = (*style.unit(rgb), alpha)
    ax.imshow(over, interpolation="nearest")
    if m.any() and m.shape[0] > 2 and m.shape[1] > 2:
        ax.contour(m.astype(float), levels=[0.5], colors=[style.unit(rgb)], linewidths=1.0)


def _image(ax, rgb: NDArray | None, cam: CameraFrame, title: str) -> None:
    if rgb is None:
        ax.imshow(np.full((cam.height, cam.width, 3), 235, dtype=np.uint8))
        ax.text(cam.width / 2, cam.height / 2, "no image", ha="center", va="center", color="grey")
    else:
        ax.imshow(rgb, interpolation="nearest")
    ax.set_xlim(-0.5, cam.width - 0.5)
    ax.set_ylim(cam.height - 0.5, -0.5)
    ax.set_xticks([]), ax.set_yticks([])
    ax.set_title(title, fontsize=10)


def _contact_pixels(view: EpisodeView) -> NDArray[np.float64]:
    """Pixels of every drawable pose's and candidate's contact point (in front of the camera)."""
    poses = [a.pose for a in view.all_poses] + [
        p for c in [*view.candidates, *(c for a in view.attempts for c in a.candidates)] for p in c.poses
    ]
    pix = [image_arrows(p, view.camera.intrinsics) for p in poses if drawable(p)]
    return np.array([ia.point for ia in pix if ia.in_front]).reshape(-1, 2)


def _zoom_panel(ax, view: EpisodeView) -> None:
    """The front panel cropped around the contact points (arrows are small at full view)."""
    cam = view.camera
    pix = _contact_pixels(view)
    _front_panel(ax, view, "front, zoomed on the contact points")
    if len(pix) == 0:
        return
    lo, hi = pix.min(axis=0), pix.max(axis=0)
    centre = (lo + hi) / 2.0
    half = max(float(np.max(hi - lo)) / 2.0 + 0.12 * cam.width, 0.15 * cam.width)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] + half, centre[1] - half)


def _front_panel(ax, view: EpisodeView, title: str = "front (before): poses, candidates, affordance") -> None:
    cam = view.camera
    _image(ax, cam.front, cam, title)
    if view.affordance is not None:
        _overlay_mask(ax, view.affordance, style.AFFORDANCE)
    heat = (
        view.heatmap
        if view.heatmap is not None
        else next((a.heatmap for a in view.attempts if a.heatmap is not None), None)
    )
    if heat is not None:
        ax.imshow(style.heatmap_rgba(heat), interpolation="nearest")
    cands = [c for c in view.candidates] + [c for a in view.attempts for c in a.candidates]
    for c in cands:
        poses = np.asarray(c.poses, dtype=np.float64).reshape(-1, 9)
        scores = np.asarray(c.scores, dtype=np.float64).reshape(-1)
        cols = style.score_colours(scores if scores.size == len(poses) else np.zeros(len(poses))) / 255.0
        for i, p in enumerate(poses):
            if not drawable(p):
                continue
            ia = image_arrows(p, cam.intrinsics)
            if ia.in_front:
                ax.scatter(
                    [ia.point[0]],
                    [ia.point[1]],
                    s=40,
                    c=[cols[i]],
                    marker="^",
                    edgecolors="black",
                    linewidths=0.5,
                    zorder=4,
                )
    size = 90.0
    for a in view.all_poses:
        tag = "A" if a is view.reference else str(a.index)
        _draw_pose_2d(ax, a, cam, tag, size)


def _scene_panel(ax, view: EpisodeView) -> None:
    cam = view.camera
    pts = np.zeros((0, 3))
    if cam.depth is not None:
        p, valid = depth_to_points(cam.depth, cam.intrinsics)
        pts = cam_points_to_world(p[valid], cam.extrinsics)
        if cam.front is not None and cam.front.shape[:2] == valid.shape:
            cols = cam.front[valid] / 255.0
        else:
            cols = np.tile(style.unit(style.CLOUD_FALLBACK), (len(pts), 1))
        keep = subsample(len(pts), MAX_CLOUD_POINTS)
        size = float(np.clip(6000.0 / max(len(keep), 1), 1.0, 8.0))
        ax.scatter(
            pts[keep, 0], pts[keep, 1], pts[keep, 2], c=cols[keep], s=size, depthshade=False, linewidths=0
        )
    anchors = [pts] if len(pts) else []
    if view.affordance is not None and cam.depth is not None:
        p, valid = depth_to_points(cam.depth, cam.intrinsics)
        on = valid & (
            np.asarray(view.affordance, dtype=bool) if view.affordance.shape == valid.shape else False
        )
        aff = cam_points_to_world(p[on], cam.extrinsics)
        keep = subsample(len(aff), MAX_CLOUD_POINTS // 4)
        ax.scatter(
            *aff[keep].T, c=[style.unit(style.AFFORDANCE)], s=4, alpha=0.5, depthshade=False, linewidths=0
        )
    for a in view.all_poses:
        if not drawable(a.pose):
            continue
        arr = world_arrows(a.pose, cam.extrinsics)
        for vec, colour in (
            (arr.up, style.outcome_colour(a.outcome)),
            (arr.forward, style.system_colour(a.system)),
        ):
            ax.quiver(*arr.point, *vec, color=style.unit(colour), linewidth=2.2, arrow_length_ratio=0.3)
        ax.scatter(
            *arr.point,
            s=30,
            c=[style.unit(style.outcome_colour(a.outcome))],
            marker=style.system_marker(a.system),
            depthshade=False,
        )
        anchors.append(np.stack([arr.point, arr.point + arr.up, arr.point + arr.forward]))
    if anchors:
        allp = np.concatenate(anchors)
        lo, hi = np.nanpercentile(allp, 1, axis=0), np.nanpercentile(allp, 99, axis=0)
        centre, half = (lo + hi) / 2.0, max(float(np.max(hi - lo)) / 2.0, 0.3) * 1.1
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_zlim(centre[2] - half, centre[2] + half)
    _, t_wc = camera_in_world(cam.extrinsics)
    ax.view_init(
        elev=float(np.degrees(np.arctan2(t_wc[2], np.hypot(t_wc[0], t_wc[1])))),
        azim=float(np.degrees(np.arctan2(t_wc[1], t_wc[0]))) + 40.0,
    )
    ax.set_title("3-D scene (world frame): depth cloud, pose arrows", fontsize=10)
    ax.tick_params(labelsize=6)
    ax.set_box_aspect((1, 1, 1))


def _depth_panel(fig, ax, cam: CameraFrame) -> None:
    if cam.depth is None:
        ax.axis("off")
        return
    d = np.where(cam.depth > 0, cam.depth, np.nan)
    im = ax.imshow(d, cmap="viridis", interpolation="nearest")
    ax.set_xticks([]), ax.set_yticks([])
    ax.set_title("depth (m)", fontsize=10)
    fig.colorbar(im, ax=ax, fraction=0.046, pad=0.02)


def _end_state_panel(ax, view: EpisodeView, a: AttemptView) -> None:
    cam = view.camera
    caption = style.attempt_caption(a.system, a.outcome, a.cause, a.displacement)
    _image(ax, a.end_state, cam, f"{a.name} end state\n{caption}")
    if a.stopped:
        ax.text(cam.width / 2, cam.height / 2, "STOP", ha="center", va="center", fontsize=16, color="grey")
    _draw_pose_2d(ax, a, cam, "", 60.0)
    colour = style.unit(style.outcome_colour(a.outcome))
    for sp in ax.spines.values():
        sp.set_edgecolor(colour)
        sp.set_linewidth(3)


def _bars_panel(ax, view: EpisodeView) -> None:
    items = [a for a in view.attempts if a.displacement is not None]
    xs = np.arange(len(items))
    vals = [a.displacement for a in items]
    cols = [style.unit(style.outcome_colour(a.outcome)) for a in items]
    edges = [style.unit(style.system_colour(a.system)) for a in items]
    ax.bar(xs, vals, width=0.6, color=cols, edgecolor=edges, linewidth=2.5)
    ax.set_xlim(-0.7, max(len(items), 2) - 0.3)
    ax.axhline(DEFAULT_SUCTION.success_threshold, color="black", linestyle="--", linewidth=1)
    ax.text(-0.65, DEFAULT_SUCTION.success_threshold, " success threshold", va="bottom", fontsize=8)
    ax.axhline(0.0, color="grey", linewidth=0.5)
    ax.set_xticks(xs, [f"{a.index}\n{a.system}" for a in items], fontsize=8)
    ax.set_ylabel("joint displacement", fontsize=9)
    ax.set_title("joint displacement per attempt", fontsize=10)
    ax.tick_params(axis="y", labelsize=8)


def _text_lines(view: EpisodeView) -> list[str]:
    lines: list[str] = []
    for k, v in view.facts.items():
        lines.append(f"{k}: {v}")
    for a in view.all_poses:
        head = f"[{a.name} · {a.system} · {a.outcome}" + (
            f" ({a.cause})]" if a.outcome == "failure" and a.cause not in ("", "none") else "]"
        )
        lines.append(head)
        for fam in list(dict.fromkeys([*a.prompts, *a.answers])):
            q = a.prompts.get(fam, "")
            ans = a.answers.get(fam, "")
            lines += textwrap.wrap(f"  {fam}: {q}", _TEXT_WIDTH, subsequent_indent="     ")[:4]
            if ans:
                lines += textwrap.wrap(f"    -> {ans}", _TEXT_WIDTH, subsequent_indent="       ")[:2]
        for c in a.candidates:
            sc = ", ".join(f"{float(s):.2f}" for s in np.asarray(c.scores).reshape(-1)[:8])
            lines.append(f"  expert {c.name}: {len(c.poses)} candidate(s), scores [{sc}]")
        lines += [f"  ! {n}" for n in a.notes]
    lines += [f"note: {n}" for n in view.notes]
    return lines


def panel_rows(lines: list[str], limit: int = MAX_TEXT_ROWS) -> list[str]:
    """The text panel's rows, at most ``limit`` (more would run into the legend).

    Wrapped lines count as the rows they take; when some are left out, the last row says how many.
    """
    rows = "\n".join(lines).split("\n")
    if len(rows) <= limit:
        return rows
    return [*rows[: limit - 1], f"... {len(rows) - limit + 1} more lines in the recording"]


def _legend(fig) -> None:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    def line(colour: tuple[int, int, int], label: str) -> Line2D:
        return Line2D([0], [0], color=style.unit(colour), linewidth=3, label=label)

    handles = [
        line(style.SUCCESS, "up arrow: success"),
        line(style.FAILURE, "up arrow: failure"),
        line(style.FAST, "forward arrow: fast system"),
        line(style.SLOW, "forward arrow: slow system"),
        line(style.ACTION, "forward arrow: dataset action"),
        Patch(color=style.unit(style.AFFORDANCE), alpha=0.5, label="affordance region"),
        Line2D(
            [0],
            [0],
            marker="^",
            linestyle="none",
            markerfacecolor=(0.92, 0.5, 0.1),
            markeredgecolor="black",
            label="expert candidates (colour = score)",
        ),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=7, fontsize=9, frameon=False)


def plot_summary(view: EpisodeView, out_path: str | Path, *, dpi: int = 110) -> Path:
    """Draws ``view`` as one PNG (see the module docstring) and returns its path."""
    _figure_backend()
    import matplotlib.pyplot as plt

    shown = [a for a in view.attempts][:MAX_END_STATES]
    n_end = max(len(shown), 1)
    fig = plt.figure(figsize=(16, 13.5), dpi=dpi, layout="constrained")
    _legend(fig)
    top, mid, bottom = fig.subfigures(3, 1, height_ratios=[3.0, 2.0, 2.0])
    ax_front = top.add_subplot(1, 3, 1)
    ax_3d = top.add_subplot(1, 3, 2, projection="3d")
    ax_depth = top.add_subplot(1, 3, 3)
    _front_panel(ax_front, view)
    _scene_panel(ax_3d, view)
    _depth_panel(top, ax_depth, view.camera)
    axes = mid.subplots(1, max(n_end + 1, 3), squeeze=False)[0]
    for ax in axes[len(shown) : -1]:
        ax.axis("off")
    _zoom_panel(axes[-1], view)
    for ax, a in zip(axes, shown, strict=False):
        _end_state_panel(ax, view, a)
    if len(view.attempts) > MAX_END_STATES:
        axes[-1].set_xlabel(f"(+{len(view.attempts) - MAX_END_STATES} more attempts)", fontsize=8)
    ax_bars, ax_text = bottom.subplots(1, 2, width_ratios=[1.0, 3.2])
    _bars_panel(ax_bars, view)
    ax_text.axis("off")
    rows = panel_rows(_text_lines(view))
    ax_text.text(
        0.0,
        1.0,
        "\n".join(rows),
        va="top",
        ha="left",
        family="monospace",
        fontsize=8,
        transform=ax_text.transAxes,
    )
    title = "prompts and answers per attempt" if view.kind == "rollout" else "facts"
    ax_text.set_title(title, fontsize=10, loc="left")
    fig.suptitle(f"{view.title}  —  task: {view.task}", fontsize=13, fontweight="bold")
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out
