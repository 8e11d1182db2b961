r"""The fast system's scaling (#17): SC-VLA fast at several data sizes and training lengths, seen and unseen.

For each data size (train frames of the demo's six categories: half successes, a quarter failures with two
corrections each, as the main job's build) and each training length, through the main job's own stages:

1. ``scvla-demo --stages=[build,train]``: the build at that size, SC-VLA trained with ``lerobot-train`` on
   it (the build's split; no ACT, no constant pose), once per length (the longer runs reuse the build);
2. ``scvla-demo --stages=[evaluate] --evaluate.max_corrections=0``: ``lerobot-eval`` of the fast system on
   ``--seen_scenes`` held-out shapes of each training category and ``--unseen_scenes`` scenes of each of the
   ten unseen categories (the same scenes for every point, so points compare pair by pair);
3. with ``--detection_root`` (a test-split dataset of the six categories, ``scvla-build-dataset
   --split=test --corrections_per_failure=1``): each point's detection and cause on its held-out failures
   (``examples/figure_slow_system.py --detection_only``), the cause's confusion matrix included;
4. two results files (``<prefix>_seen.json``, ``<prefix>_unseen.json``), a row per point with its episodes,
   the main job's default (600 frames, 800 steps) the reference; ``<prefix>_detection_seen.json`` with the
   points' held-out detection and cause; and a plot of the success rates.

A point whose per-point results file exists is not run again, so an interrupted study resumes. Example (what
docs/evaluation.md reports)::

    scvla-build-dataset --task=StorageFurniture,Refrigerator,Microwave,Laptop,Box,TrashCan --split=test \
        --repo_id=local/test6 --root=outputs/test6 --num_success=120 --num_failure=330 \
        --corrections_per_failure=1 --image_size=96
    python examples/fast_scaling.py --output_dir=outputs/fast_scaling --detection_root=outputs/test6 \
        --results_prefix=docs/results/fast_scaling --plot=docs/images/fast_scaling.png
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_scvla.results_file import ResultsFile, RunResult

DEFAULT_POINT = (600, 800)
"""The main job's build size and training length (``make demo``): every point faces it."""


def _ints(text: str) -> list[int]:
    return [int(v) for v in text.split(",") if v.strip()]


def _demo(args: list[str], log: Path) -> None:
    cmd = ["scvla-demo", *args]
    print(" ", " ".join(cmd), flush=True)
    with open(log, "a") as f:
        proc = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT)
    if proc.returncode != 0:
        raise RuntimeError(f"scvla-demo failed (exit {proc.returncode}); see {log}.")


def point_file(out: Path, frames: int, steps: int, split: str) -> Path:
    """The per-point results file of ``split`` (``seen`` | ``unseen``)."""
    return out / "results" / f"scale_fast_{frames}frames_{steps}steps_{split}.json"


def run_point(out: Path, frames: int, steps: int, first_steps: int, scenes: dict[str, int]) -> None:
    """Builds (once per size), trains and evaluates one point, skipping what its files show done."""
    if frames % 4:
        raise ValueError(f"{frames} frames: a data size must be a multiple of 4 (successes + 2 x failures).")
    log = out / "log.txt"
    here = out / f"f{frames}_s{steps}"
    summary = here / "summary.json"
    if not summary.is_file() or "train" not in json.loads(summary.read_text()):
        no_baselines = ["--train.act_steps=0", "--train.constant_steps=0", f"--train.steps={steps}"]
        if steps == first_steps:
            _demo([f"--output_dir={here}", "--stages=[build,train]", f"--build.num_success={frames // 2}",
                   f"--build.num_failure={frames // 4}", "--build.test_num_success=0",
                   "--build.test_num_failure=0", "--build.num_workers=2", *no_baselines], log)  # fmt: skip
        else:  # the same build, another training length
            here.mkdir(parents=True, exist_ok=True)
            shutil.copy(out / f"f{frames}_s{first_steps}" / "summary.json", summary)
            _demo([f"--output_dir={here}", "--stages=[train]", *no_baselines], log)
    for split, per_category in scenes.items():
        target = point_file(out, frames, steps, split)
        if target.is_file():
            continue
        run_dir = here if split == "seen" else Path(f"{here}_{split}")
        run_dir.mkdir(parents=True, exist_ok=True)
        if run_dir != here:
            shutil.copy(summary, run_dir / "summary.json")
        task = [] if split == "seen" else [f"--evaluate.task={split}"]
        _demo([f"--output_dir={run_dir}", "--stages=[evaluate]", "--evaluate.max_corrections=0", *task,
               f"--evaluate.scenes_per_category={per_category}", f"--evaluate.results_file={target}"],
              log)  # fmt: skip


def detection_file(out: Path, frames: int, steps: int) -> Path:
    """The per-point held-out detection and cause file (``figure_slow_system.py --detection_only``)."""
    return out / "results" / f"detection_seen_{frames}frames_{steps}steps.json"


def run_detection(out: Path, frames: int, steps: int, root: str, repo_id: str, image_size: int) -> None:
    """Asks the point's checkpoint about the held-out frames of ``root`` (skipped when its file exists)."""
    target = detection_file(out, frames, steps)
    if target.is_file():
        return
    summary = json.loads((out / f"f{frames}_s{steps}" / "summary.json").read_text())
    checkpoint = summary["train"]["scvla"]["checkpoint"]
    script = Path(__file__).with_name("figure_slow_system.py")
    cmd = [sys.executable, str(script), f"--checkpoint={checkpoint}", f"--test_root={root}",
           f"--test_repo_id={repo_id}", f"--image_size={image_size}", "--detection_only",
           f"--output_json={target}", f"--work_dir={out / 'detection'}"]  # fmt: skip
    print(" ", " ".join(cmd), flush=True)
    with open(out / "log.txt", "a") as f:
        proc = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT)
    if proc.returncode != 0:
        raise RuntimeError(f"figure_slow_system.py failed (exit {proc.returncode}); see {out / 'log.txt'}.")


def combine_detection(out: Path, sizes: list[int], lengths: list[int], command: list[str]) -> dict[str, Any]:
    """The points' held-out detection and cause figures in one record (with the first file's provenance)."""
    points = []
    first: dict[str, Any] = {}
    for frames in sizes:
        for steps in lengths:
            record = json.loads(detection_file(out, frames, steps).read_text())
            first = first or record
            points.append({"frames": frames, "steps": steps, **record["held_out"]})
    keep = ("commit", "lock_sha256", "environment", "created")
    return {"command": command, **{k: first.get(k) for k in keep}, "points": points}


def combine(out: Path, sizes: list[int], lengths: list[int], split: str, command: list[str]) -> ResultsFile:
    """One results file of ``split``: a row per point (its fast row), the main job's default the reference."""
    runs: list[RunResult] = []
    files = []
    for frames in sizes:
        for steps in lengths:
            f = ResultsFile.load(point_file(out, frames, steps, split))
            files.append(f)
            run = f.run("SC-VLA fast")
            run.name = f"Fast, {frames} frames, {steps} steps"
            run.settings = {**run.settings, "frames": frames, "steps": steps}
            runs.append(run)
    first = files[0]
    for f in files[1:]:
        if f.scenes != first.scenes:
            raise ValueError(f"The {split} points were evaluated on different scenes; rerun them.")
    reference = next(
        (r.name for r in runs if (r.settings["frames"], r.settings["steps"]) == DEFAULT_POINT), ""
    )
    return ResultsFile(
        title=f"SC-VLA fast scaling ({split})",
        command=command,
        commit=first.commit,
        lock_sha256=first.lock_sha256,
        environment=first.environment,
        created=max(f.created for f in files),
        scenes=first.scenes,
        runs=runs,
        reference=reference,
    )


def _interval(run: RunResult, n_boot: int = 10_000) -> tuple[float, float]:
    outcomes = np.array([float(e.success) for e in run.episodes])
    means = outcomes[np.random.default_rng(0).integers(0, len(outcomes), (n_boot, len(outcomes)))].mean(1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return float(lo), float(hi)


def plot(files: dict[str, ResultsFile], path: Path) -> Path:
    """Success against train frames, a line per training length, a panel per split (95 % bootstrap bars)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(files), figsize=(5.2 * len(files), 3.8), squeeze=False)
    for ax, (split, results) in zip(axes[0], files.items(), strict=True):
        lengths = sorted({r.settings["steps"] for r in results.runs})
        for steps in lengths:
            runs = sorted((r for r in results.runs if r.settings["steps"] == steps),
                          key=lambda r: r.settings["frames"])  # fmt: skip
            x = [r.settings["frames"] for r in runs]
            y = np.array([r.success for r in runs])
            bounds = np.array([_interval(r) for r in runs])
            err = np.stack([y - bounds[:, 0], bounds[:, 1] - y])
            ax.errorbar(x, 100 * y, yerr=100 * err, marker="o", capsize=3, label=f"{steps} steps")
        ax.set_xscale("log", base=2)
        ax.set_xticks(sorted({r.settings["frames"] for r in results.runs}))
        ax.get_xaxis().set_major_formatter(matplotlib.ticker.ScalarFormatter())
        ax.set_xlabel("train frames (six categories)")
        ax.set_ylabel("success (%)")
        ax.set_title(f"{split}: {results.scenes.get('episodes', '?')} episodes per point")
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle("SC-VLA fast system (tiny backbone from scratch, 96 px, batch 8)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


def main(argv: list[str] | None = None) -> int:
    """Runs (or resumes) the study and writes its results files and plot; returns 0."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", default="600,2400,9600", help="train frames per point")
    parser.add_argument("--steps", default="800,2400", help="training lengths (optimizer steps, batch 8)")
    parser.add_argument("--seen_scenes", type=int, default=34, help="held-out shapes per training category")
    parser.add_argument("--unseen_scenes", type=int, default=20, help="scenes per unseen category")
    parser.add_argument("--output_dir", default="outputs/fast_scaling")
    parser.add_argument(
        "--results_prefix", default="", help="writes <prefix>_seen.json, <prefix>_unseen.json"
    )
    parser.add_argument("--plot", default="", help="the plot's PNG")
    parser.add_argument("--detection_root", default="", help="a test-split dataset for detection and cause")
    parser.add_argument("--detection_repo_id", default="local/test6")
    parser.add_argument("--image_size", type=int, default=96, help="the main job's build image size")
    args = parser.parse_args(argv)
    sizes, lengths = _ints(args.sizes), sorted(_ints(args.steps))
    out = Path(args.output_dir)
    (out / "results").mkdir(parents=True, exist_ok=True)
    scenes = {"seen": args.seen_scenes, "unseen": args.unseen_scenes}
    start = time.time()
    for frames in sizes:
        for steps in lengths:
            print(f"point: {frames} frames, {steps} steps ({time.time() - start:.0f} s)", flush=True)
            run_point(out, frames, steps, lengths[0], scenes)
            if args.detection_root:
                run_detection(
                    out, frames, steps, args.detection_root, args.detection_repo_id, args.image_size
                )
    command = ["python", "examples/fast_scaling.py", *(sys.argv[1:] if argv is None else argv)]
    files = {split: combine(out, sizes, lengths, split, command) for split in scenes}
    for split, results in files.items():
        for run in results.runs:
            print(f"{split:<7} {run.name:<32} {run.success:.1%}")
        if args.results_prefix:
            print(f"results: {results.save(f'{args.results_prefix}_{split}.json')}")
    if args.detection_root:
        record = combine_detection(out, sizes, lengths, command)
        for p in record["points"]:
            causes = " / ".join(f"{p['cause'][c]:.2f}" for c in ("position", "rotation", "both"))
            auc = p["auc_done_vs_failed"]
            print(f"held-out {p['frames']} frames, {p['steps']} steps: cause {causes}, AUC {auc}")
        if args.results_prefix:
            path = Path(f"{args.results_prefix}_detection_seen.json")
            path.write_text(json.dumps(record, indent=1) + "\n")
            print(f"results: {path}")
    if args.plot:
        print(f"plot: {plot(files, Path(args.plot))}")
    print(f"done in {time.time() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
