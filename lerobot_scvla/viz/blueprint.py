"""Default Rerun blueprints: how the views are laid out when a recording opens.

SC-VLA samples and rollouts (:func:`scvla_blueprint`)::

    ┌──────────────────────────┬────────────────────┬───────────────────┬─────────────────────┐
    │                          │ front (before):    │ end state (after) │ attempt: pose,      │
    │  3-D scene, world frame: │ poses, candidates, │ + current pose    │ outcome, cause,     │
    │  camera frustum + front  │ affordance, heat   │                   │ prompts and answers │
    │  image, point cloud,     ├────────────────────┼───────────────────┤                     │
    │  affordance, pose arrows,│ depth              │ summary (task,    ├─────────────────────┤
    │  candidates              │                    │ scene, outcomes)  │ log (one line per   │
    ├──────────────────────────┴────────────────────┴───────────────────┤ prompt / answer /   │
    │ joint displacement, success threshold, success, policy seconds    │ expert / outcome)   │
    └───────────────────────────────────────────────────────────────────┴─────────────────────┘

Plain LeRobot datasets (:func:`dataset_blueprint`): a grid of one image view per camera key, one time-series
view per vector feature (named per dimension) and the task text, as ``lerobot-dataset-viz`` lays them out.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import rerun.blueprint as rrb

from lerobot_scvla.viz import paths


def _generic_views(images: Sequence[str], depths: Sequence[str], vectors: Sequence[str]) -> list[Any]:
    views: list[Any] = [rrb.Spatial2DView(origin=k, name=k) for k in (*images, *depths)]
    views += [rrb.TimeSeriesView(origin=k, name=k) for k in vectors]
    return views


def scvla_blueprint(
    timeline: str = paths.ATTEMPT_TIMELINE,
    extra_images: Sequence[str] = (),
    extra_depths: Sequence[str] = (),
    extra_vectors: Sequence[str] = (),
) -> rrb.Blueprint:
    """The layout of an SC-VLA sample or rollout (see the module docstring).

    Args:
        timeline: the timeline the time panel shows (``attempt`` for rollouts, ``frame_index`` for datasets).
        extra_images: image keys outside the schema, shown in a tab beside the curves.
        extra_depths: depth keys outside the schema.
        extra_vectors: vector keys outside the schema (as scalar curves).
    """
    three_d = rrb.Spatial3DView(
        origin=paths.WORLD,
        name="3-D scene (world frame)",
        contents=["+ $origin/**", f"- {paths.END_STATE}/**", f"- {paths.DEPTH}/**"],
    )
    front = rrb.Spatial2DView(origin=paths.FRONT, name="front (before) · poses · candidates")
    end = rrb.Spatial2DView(origin=paths.END_STATE, name="end state (after)")
    depth = rrb.Spatial2DView(origin=paths.DEPTH, name="depth (m)")
    summary = rrb.TextDocumentView(origin=paths.SUMMARY, name="summary")
    curves: Any = rrb.TimeSeriesView(origin=paths.CURVES, name="joint displacement · success")
    extras = _generic_views(extra_images, extra_depths, extra_vectors)
    if extras:
        curves = rrb.Tabs(curves, *extras)
    attempt = rrb.TextDocumentView(origin=paths.ATTEMPT_TEXT, name="attempt: prompts and answers")
    log = rrb.TextLogView(origin=paths.LOG, name="log")
    left = rrb.Vertical(
        rrb.Horizontal(
            three_d,
            rrb.Vertical(rrb.Horizontal(front, end), rrb.Horizontal(depth, summary)),
            column_shares=[1.1, 2.0],
        ),
        curves,
        row_shares=[3.0, 1.0],
    )
    layout = rrb.Horizontal(left, rrb.Vertical(attempt, log, row_shares=[2.0, 1.0]), column_shares=[3.2, 1.0])
    return rrb.Blueprint(
        layout,
        rrb.TimePanel(timeline=timeline),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
    )


def dataset_blueprint(features: Mapping[str, Mapping[str, Any]]) -> rrb.Blueprint:
    """A dataset's layout: SC-VLA's for SC-VLA samples, else a grid like lerobot-dataset-viz's."""
    from lerobot_scvla.viz.log_sample import generic_keys, is_scvla_features, schema_keys

    if is_scvla_features(features):
        extra = {k: v for k, v in features.items() if k not in schema_keys()}
        images, depths, vectors = generic_keys(extra)
        return scvla_blueprint(paths.FRAME_TIMELINE, images, depths, vectors)
    images, depths, vectors = generic_keys(features)
    views = _generic_views(images, depths, vectors)
    views.append(rrb.TextDocumentView(origin=paths.TASK, name="task"))
    return rrb.Blueprint(rrb.Grid(*views), rrb.TimePanel(timeline=paths.FRAME_TIMELINE))
