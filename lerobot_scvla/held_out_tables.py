"""Tables of the slow system's held-out cause figures (``examples/figure_slow_system.py --detection_only``).

A held-out results file holds, under ``held_out``, detection and cause accuracy per true cause and the cause's
confusion matrix on a test-split dataset's frames, and under ``training`` what the checkpoint was trained on
(:func:`training_summary`). One file renders as its confusion matrix (:func:`render_cause_confusion`), and
by where the failures' contacts lay when the file lists its answers (:func:`render_cause_places`); several
named in one marker render as a row each (:func:`render_cause_comparison`), for checkpoints asked about the
same held-out frames.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from lerobot.utils.constants import TRAINING_STATE_DIR, TRAINING_STEP

from lerobot_scvla.policy.configuration_blocks import CoFinetuneConfig

HELD_OUT_KEY = "held_out"


def is_held_out(data: Mapping[str, Any]) -> bool:
    """Whether a results file's JSON holds held-out detection and cause figures."""
    return isinstance(data.get(HELD_OUT_KEY), dict) and "cause" in data[HELD_OUT_KEY]


def training_summary(checkpoint: str | Path) -> dict[str, Any]:
    """What an SC-VLA checkpoint was trained on, read from its ``train_config.json`` (``{}`` if absent).

    Returns:
        ``dataset`` (repo id), ``steps`` (the run's schedule), ``trained_steps`` (the step this checkpoint
        was saved at, from LeRobot's ``training_state/training_step.json`` beside it; ``None`` if absent),
        ``batch_size``, ``seed`` (the run's ``--seed``), ``optimizer_lr`` (the peak learning rate),
        ``families`` (the prompt families' sampling weights, those above zero),
        ``cause_balance``, ``view_rotation_deg``, ``cause_surface`` (the cause prompt quotes the surface
        at the contact) and the tiny backbone's ``image_grid`` and ``vision_trainable_stages`` (``None`` for
        another backbone).
    """
    path = Path(checkpoint) / "train_config.json"
    if not path.is_file():
        return {}
    cfg = json.loads(path.read_text())
    state_dir = Path(checkpoint).parent / TRAINING_STATE_DIR
    trained_steps = None
    if (state_dir / TRAINING_STEP).is_file():
        # LeRobot's own reader; imported here because its module loads the policy stack (about 6 s), which
        # the tables CLI, importing this module, never needs.
        from lerobot.common.train_utils import load_training_step

        trained_steps = load_training_step(state_dir)
    policy = cfg.get("policy", {})
    co = policy.get("cofinetune", {})
    tiny = policy.get("tiny", {}) if policy.get("backbone") == "tiny" else {}
    families = {
        name: co[f"{name}_weight"]
        for name in CoFinetuneConfig().family_weights
        if co.get(f"{name}_weight", 0) > 0
    }
    return {
        "dataset": cfg.get("dataset", {}).get("repo_id"),
        "steps": cfg.get("steps"),
        "trained_steps": trained_steps,
        "batch_size": cfg.get("batch_size"),
        "seed": cfg.get("seed"),
        "optimizer_lr": policy.get("optimizer_lr"),
        "families": families,
        "cause_balance": co.get("cause_balance"),
        "view_rotation_deg": policy.get("augment", {}).get("view_rotation_deg"),
        "cause_surface": bool(policy.get("ablations", {}).get("cause_surface", False)),
        "image_grid": tiny.get("image_grid"),
        "vision_trainable_stages": tiny.get("vision_trainable_stages"),
    }


def _training_label(data: Mapping[str, Any]) -> str:
    t = data.get("training") or {}
    if not t:
        return f"`{data.get('checkpoint', '?')}`"
    families = t.get("families") or {}
    fam = (
        "all prompts"
        if len(families) == len(CoFinetuneConfig().family_weights) and len(set(families.values())) == 1
        else ", ".join(f"{k} {v:g}" for k, v in families.items())
    )
    steps = t.get("steps")
    trained = t.get("trained_steps")
    schedule = f"{trained} of {steps} steps" if trained is not None and trained != steps else f"{steps} steps"
    parts = [f"`{t.get('dataset')}`", f"{schedule} × {t.get('batch_size')}", fam]
    if t.get("image_grid"):
        parts.append(f"{t['image_grid']}×{t['image_grid']} image tokens")
    if t.get("vision_trainable_stages"):
        parts.append(f"the encoder's last {t['vision_trainable_stages']} stages trained")
    if t.get("view_rotation_deg"):
        parts.append(f"view rotation {t['view_rotation_deg']:g}°")
    if t.get("cause_balance"):
        parts.append("cause balance")
    if t.get("cause_surface"):
        parts.append("the surface at the contact quoted")
    if t.get("optimizer_lr") is not None:
        parts.append(f"peak lr {t['optimizer_lr']:g}")
    if t.get("seed") is not None:
        parts.append(f"seed {t['seed']}")
    return ", ".join(parts)


def _footer(files: Sequence[Mapping[str, Any]]) -> str:
    return (
        "Commands: "
        + "; ".join(
            f"`{' '.join(d.get('command', []))}` (commit `{str(d.get('commit', '?'))[:12]}`, "
            f"{str(d.get('created', '?'))[:10]})"
            for d in files
        )
        + "."
    )


def render_cause_confusion(data: Mapping[str, Any]) -> str:
    """One checkpoint's cause on held-out failures: a row per true cause, its answers and its accuracy."""
    held = data[HELD_OUT_KEY]
    words = list(held["cause_confusion"])
    lines = [
        f"| true cause (held-out failures) | {' | '.join(words)} | accuracy |",
        "|---|" + "---|" * len(words) + "---|",
    ]
    for truth in words:
        row = held["cause_confusion"][truth]
        cells = [f"{truth} ({held['cause_n'][truth]})", *(str(row.get(w, 0)) for w in words)]
        lines.append("| " + " | ".join([*cells, f"{held['cause'][truth]:.2f}"]) + " |")
    trained = f"Trained on {_training_label(data)}. " if data.get("training") else ""
    places = render_cause_places(held.get("cause_answers") or [], words)
    return "\n".join([*lines, "", *places, trained + _footer([data])]) + "\n"


EDGE_BAND_PX = 3.0
"""A contact whose image point is within this many pixels of the seen region's edge is "at the edge"."""


def render_cause_places(answers: Sequence[Mapping[str, Any]], words: Sequence[str]) -> list[str]:
    """The cause's answers by where the executed contact lay, as table lines (``[]`` without places).

    ``answers`` are a held-out file's ``cause_answers``, each with ``cause``, ``answer`` and, when its scene
    regenerated, ``place`` and ``edge_px`` (:mod:`lerobot_scvla.sim.contact_place`). A row per true cause and
    place: the failures, their answers and the share right, split at :data:`EDGE_BAND_PX` from the region's
    edge (the failures whose region is not seen count in neither split); then the answers by the executed
    pose's tilt (``rotation_error_deg``) in :data:`TILT_BANDS_DEG`.
    """
    placed = [a for a in answers if a.get("place")]
    if not placed:
        return []
    edge = f"{EDGE_BAND_PX:g} px"
    lines = [
        "By where the executed contact lay (the scene drawn again from its key), and whether its image point "
        f"is within {edge} of the seen region's edge:",
        "",
        f"| true cause | contact | failures | {' | '.join(words)} | right | right, within {edge} of the edge "
        f"| right, farther |",
        "|---|---|---|" + "---|" * len(words) + "---|---|---|",
    ]

    def share(rows: Sequence[Mapping[str, Any]]) -> str:
        right = sum(r["answer"] == r["cause"] for r in rows)
        return f"{right}/{len(rows)}" if rows else "—"

    for truth in words:
        rows = [a for a in placed if a["cause"] == truth]
        counts: dict[str, int] = {}
        for a in rows:
            counts[a["place"]] = counts.get(a["place"], 0) + 1
        for place in sorted(counts, key=lambda k: (-counts[k], k)):
            group = [a for a in rows if a["place"] == place]
            near = [a for a in group if a.get("edge_px") is not None and abs(a["edge_px"]) <= EDGE_BAND_PX]
            far = [a for a in group if a.get("edge_px") is not None and abs(a["edge_px"]) > EDGE_BAND_PX]
            answered = [str(sum(a["answer"] == w for a in group)) for w in words]
            right = sum(a["answer"] == truth for a in group) / len(group)
            cells = [truth, place, str(len(group)), *answered, f"{right:.2f}", share(near), share(far)]
            lines.append("| " + " | ".join(cells) + " |")
    return [*lines, "", *_tilt_lines(answers)]


TILT_BANDS_DEG = (30.0, 40.0, 50.0, 60.0)
"""The edges of the tilt bands (degrees of the executed up from the movable plane's inward normal); the
first is the rotation error's threshold."""


def _tilt_lines(answers: Sequence[Mapping[str, Any]]) -> list[str]:
    """The answers by the executed pose's tilt: whether a rotation error was seen right, and the cause."""
    tilted = [a for a in answers if a.get("rotation_error_deg") is not None]
    if not tilted:
        return []
    rotation_words = ("rotation", "both")
    edges = (0.0, *TILT_BANDS_DEG, math.inf)
    lines = [
        "By the executed up's tilt from the movable plane's normal (a rotation error above "
        f"{TILT_BANDS_DEG[0]:g}°): whether the answer saw the rotation error right, and the cause:",
        "",
        "| tilt | failures | rotation error seen right | cause right |",
        "|---|---|---|---|",
    ]
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        group = [a for a in tilted if lo <= a["rotation_error_deg"] < hi]
        if not group:
            continue
        seen = sum((a["answer"] in rotation_words) == (a["cause"] in rotation_words) for a in group)
        right = sum(a["answer"] == a["cause"] for a in group)
        band = f"{lo:g}–{hi:g}°" if math.isfinite(hi) else f"≥ {lo:g}°"
        n = len(group)
        lines.append(f"| {band} | {n} | {seen / n:.2f} | {right / n:.2f} |")
    return [*lines, ""]


def render_cause_comparison(files: Sequence[Mapping[str, Any]]) -> str:
    """Several checkpoints asked about the same held-out frames: cause accuracy per cause, detection AUC.

    The AUC is left out (``—``) for a checkpoint that was not trained to detect.

    Raises:
        ValueError: if the files did not ask about the same number of failures per cause.
    """
    counts = [f[HELD_OUT_KEY]["cause_n"] for f in files]
    if any(c != counts[0] for c in counts[1:]):
        raise ValueError(
            f"The held-out files asked about different failures ({counts}); compare files of one test set."
        )
    words = list(counts[0])
    head = " | ".join(f"{w} ({counts[0][w]})" for w in words)
    lines = [f"| trained on | cause: {head} | lowest | detection AUC |", "|---|" + "---|" * (len(words) + 2)]
    for data in files:
        held = data[HELD_OUT_KEY]
        acc = [held["cause"][w] for w in words]
        auc = held.get("auc_done_vs_failed")
        cells = [_training_label(data), *(f"{a:.2f}" for a in acc), f"{min(acc):.2f}"]
        families = (data.get("training") or {}).get("families")  # None: not recorded, assume it detects
        detect_trained = families is None or "detect" in families
        cells.append(f"{auc:.3f}" if detect_trained and auc is not None and not math.isnan(auc) else "—")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join([*lines, "", _footer(files)]) + "\n"


__all__ = [
    "HELD_OUT_KEY",
    "is_held_out",
    "render_cause_comparison",
    "render_cause_confusion",
    "render_cause_places",
    "training_summary",
]
