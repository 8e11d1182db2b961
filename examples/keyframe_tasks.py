r"""The keyframe-task chain: scripted demonstrations -> LeRobotDataset -> lerobot-train -> lerobot-eval.

SAPIEN analogs of the paper's five RLBench tasks (Appendix F; docs/keyframe_tasks.md), not RLBench:

1. ``scvla-build-keyframe-demos``' builder: the scripted demonstrator's keyframes on ``--demos`` training
   scenes per task (the env's train split), one frame per keyframe;
2. ``lerobot-train``, the same step budget and batch size for each: SC-VLA (tiny backbone from scratch, fast
   prompt only: the front image and the task; the 7-DoF answer) and LeRobot's ACT (ResNet-18 from scratch,
   the front image and the state, ``chunk_size=1``);
3. ``lerobot-eval --env.type=sapien_keyframes --env.split=test`` on ``--trials`` test scenes per task for
   both, and the privileged ``scvla_demonstrator`` oracle on the same scenes (the ceiling);
4. a results file (``docs/results/keyframe_tasks.json``): per row, success overall and per task, and each
   episode's outcome, so rows compare pair by pair.

With ``--slow`` SC-VLA trains instead on ``scvla-build-keyframe-faults``' dataset of the same training seeds
(every keyframe clean and with each fault: the fast prompt on every frame, detection, cause and correction on
the faulty ones) and is evaluated twice with the same checkpoint and keyframe budget: **Fast**
(``--policy.slow.max_corrections=0``) and **Fast + Slow** (the slow system after every keyframe, up to
``--max_corrections`` corrections per episode, each spending one of the episode's keyframes). Its held-out
detection, cause and corrections (the fault dataset of the test scenes) go to ``<results_file>`` with
``_detection`` before the suffix. With ``--experts`` the same checkpoint also runs as **Fast-then-Experts**
(``--policy.ablations.slow_system=fast_then_experts --policy.experts.name=grasp``: every grasp the fast
system answers placed, and the pull after it aimed, by the grasp expert from the env's depth; no detection),
with its expert figures (``expert_figures``); with ``--slow --experts`` also as **Fast + Slow, grasp
expert** (the slow system after every keyframe, a correction that grasps placed by the expert at the model's
orientation). ``--detect_threshold`` is both Fast + Slow rows' ``--policy.slow.detect_threshold``.
``--position_offset=MIN,MAX`` sizes the position faults of
both fault datasets (m; default 2-5 cm); ``--fit_check`` also runs Fast on the first ``--trials`` training
scenes (its keyframe error there, in the Fast row's figures: does it fit its own demonstrations?).

Example (what docs/keyframe_tasks.md reports)::

    python examples/keyframe_tasks.py --demos=50 --trials=10 --steps=600 \
        --results_file=docs/results/keyframe_tasks.json
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

from dataset_builders.keyframe_demos.build import build_keyframe_demos
from dataset_builders.keyframe_demos.config import BuildKeyframeDemosConfig
from dataset_builders.keyframe_faults.build import build_keyframe_faults
from dataset_builders.keyframe_faults.config import BuildKeyframeFaultsConfig
from lerobot_scvla.cpl.checkpoints import PREPROCESSOR_FILE
from lerobot_scvla.eval_runner import lerobot_eval_executable
from lerobot_scvla.policy.train import lerobot_train_executable
from lerobot_scvla.results_file import EpisodeOutcome, ResultsFile, RunResult, provenance
from lerobot_scvla.sim.keyframe_tasks.faults import POSITION_OFFSET
from lerobot_scvla.sim.keyframe_tasks.tasks import TASK_NAMES

REPO_ID = "local/scvla_keyframe_demos"
FAULTS_REPO_ID = "local/scvla_keyframe_faults"
FAULTS_TEST_REPO_ID = "local/scvla_keyframe_faults_test"
ACT_ARGS = ["--policy.type=act", "--policy.chunk_size=1", "--policy.n_action_steps=1",
            "--policy.use_vae=false", "--policy.pretrained_backbone_weights=null"]  # fmt: skip


def _offset_range(text: str) -> tuple[float, float]:
    """``MIN,MAX`` (m) for ``--position_offset``."""
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected MIN,MAX in metres, got {text!r}") from None
    return lo, hi


def _fast_inputs(checkpoint: Path) -> str:
    """What the checkpoint's fast prompt sees: the image, the task and (if it names it) the step."""
    steps = json.loads((checkpoint / PREPROCESSOR_FILE).read_text())
    named = any(s.get("config", {}).get("keyframe_steps") for s in steps.get("steps", []))
    return "image + task + the keyframe's step" if named else "image + task"


def _run(cmd: list[str], log: Path) -> float:
    start = time.time()
    with open(log, "w") as f:
        proc = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT)
    if proc.returncode != 0:
        raise RuntimeError(f"{Path(cmd[0]).name} failed (exit {proc.returncode}); see {log}.")
    return time.time() - start


def train(
    name: str,
    args: list[str],
    data: Path,
    out: Path,
    steps: int,
    batch_size: int,
    repo_id: str = REPO_ID,
    reuse: bool = False,
) -> tuple[Path, float]:
    """``lerobot-train`` of one row on ``data``; returns its checkpoint and wall time.

    With ``reuse``, a checkpoint already in ``<out>/<name>`` is returned as it is (0 s): only for a rerun
    of the same command, e.g. after an evaluation failed.
    """
    checkpoint = out / name / "checkpoints" / "last" / "pretrained_model"
    if reuse and (checkpoint / "config.json").is_file():
        print(f"reusing {checkpoint}")
        return checkpoint, 0.0
    cmd = [
        lerobot_train_executable(), *args, f"--dataset.repo_id={repo_id}", f"--dataset.root={data}",
        f"--output_dir={out / name}", f"--steps={steps}", f"--batch_size={batch_size}", "--policy.device=cpu",
        "--policy.push_to_hub=false", "--wandb.enable=false", "--num_workers=0",
        f"--log_freq={max(1, steps // 10)}", f"--save_freq={steps}",
    ]  # fmt: skip
    shutil.rmtree(out / name, ignore_errors=True)  # lerobot-train refuses an existing output folder
    seconds = _run(cmd, out / f"{name}_train.log")
    print(f"trained {name}: {steps} steps in {seconds:.0f} s")
    return checkpoint, seconds


def evaluate(
    name: str, policy: list[str], out: Path, trials: int, image_size: int, seed: int, split: str = "test"
) -> RunResult:
    """``lerobot-eval`` of one row on every task's ``split`` scenes; its outcomes per task and episode."""
    eval_dir = out / f"eval_{name}"
    cmd = [
        lerobot_eval_executable(), *policy, "--policy.device=cpu", "--env.type=sapien_keyframes",
        "--env.task=all", f"--env.split={split}", f"--env.image_size={image_size}",
        f"--eval.n_episodes={trials}", "--eval.batch_size=2", "--eval.use_async_envs=false", f"--seed={seed}",
        f"--output_dir={eval_dir}",
    ]  # fmt: skip
    seconds = _run(cmd, out / f"eval_{name}.log")
    info = json.loads((eval_dir / "eval_info.json").read_text())
    episodes = [
        EpisodeOutcome(row["task_group"], seed + i, bool(s), 0)
        for row in info["per_task"]
        for i, s in enumerate(row["metrics"]["successes"])
    ]
    per_task = {t: info["per_group"][t]["pc_success"] / 100.0 for t in TASK_NAMES}
    success = sum(e.success for e in episodes) / len(episodes)
    print(f"evaluated {name}: {success:.1%} in {seconds:.0f} s ({per_task})")
    return RunResult(name, {}, success, len(episodes), 0.0, per_task, None, round(seconds, 1), episodes)


def rollout_figures(log: Path, n_episodes: int, image_size: int, threshold: float = 0.5) -> dict[str, object]:
    """An SC-VLA row's figures from its policy rollout log.

    Keyframes, detections and corrections per episode, and per task: how far the sent keyframes' points were
    from the demonstrator's keyframe of the same index (cm, median; privileged, read after the run), the
    share of checked keyframes detection rejected, and the corrections sent; for each episode's first
    correction (``first_correction``), how far the rejected keyframe and the correction sent in its place were
    from the demonstrator's keyframe the rejected one stood for.
    """
    import numpy as np

    from lerobot_scvla.policy.slow_system import DETECT_SCORE
    from lerobot_scvla.rollout_log import CORRECTION, PolicyAttemptRecord, read_records
    from lerobot_scvla.sim.keyframe_tasks.codec import encode_keyframe
    from lerobot_scvla.sim.keyframe_tasks.keyframe_world import demonstrator_keyframes
    from lerobot_scvla.sim.keyframe_tasks.visuals import front_camera_matrices

    records = [r for r in read_records(log) if isinstance(r, PolicyAttemptRecord)]
    per_task: dict[str, dict[str, float]] = {}
    for task in TASK_NAMES:
        mine = [r for r in records if r.category == task]
        if not mine:
            continue
        _, ext = front_camera_matrices(image_size, task)
        plans = {seed: [encode_keyframe(k, "camera", ext) for k in demonstrator_keyframes(task, seed)]
                 for seed in {r.scene_index for r in mine}}  # fmt: skip
        errors = [
            float(np.linalg.norm(np.asarray(r.pose[:3]) - plans[r.scene_index][r.attempt][:3]))
            for r in mine
            if r.attempt < len(plans[r.scene_index])
        ]
        p_yes = [r.scores[DETECT_SCORE] for r in mine if DETECT_SCORE in r.scores]
        per_task[task] = {
            "keyframe_error_cm_median": round(100 * float(np.median(errors)), 1),
            "rejected": round(sum(p < threshold for p in p_yes) / len(p_yes), 3) if p_yes else 0.0,
            "corrections": sum(r.decision.startswith(CORRECTION) for r in mine),
        }
        pairs = _first_corrections(mine, plans)
        if pairs:
            rejected, corrected = np.array(pairs).T
            per_task[task]["first_correction"] = {
                "n": len(pairs),
                "rejected_cm_median": round(100 * float(np.median(rejected)), 1),
                "corrected_cm_median": round(100 * float(np.median(corrected)), 1),
                "closer": round(float(np.mean(corrected < rejected)), 3),
            }
    n_corrections = sum(r.decision.startswith(CORRECTION) for r in records)
    return {
        "keyframes_per_episode": round(len(records) / n_episodes, 3),
        "detections_per_episode": round(sum(DETECT_SCORE in r.scores for r in records) / n_episodes, 3),
        "corrections_per_episode": round(n_corrections / n_episodes, 3),
        "per_task": per_task,
    }


def expert_figures(log: Path, image_size: int) -> dict[str, object]:
    """A grasp-expert row's expert figures per task (Fast-then-Experts, Fast + Slow), from its rollout log.

    Grasps the expert placed and found none for, pulls it sent and could not aim; how far it moved the fast
    system's grasp and how far its grasp was from the demonstrator's grasp keyframe (cm, median; privileged,
    read after the run); the expert's time per call (s, median, on the machine that ran it).
    """
    import numpy as np

    from lerobot_scvla.policy.keyframe_experts import NO_GRASP
    from lerobot_scvla.policy.keyframe_grasping import (
        EXPERT_GRASP,
        EXPERT_PULL,
        GRASP_MOVE,
        PULL_AIMED,
    )
    from lerobot_scvla.policy.keyframe_slow_system import NO_GRASP_FOUND
    from lerobot_scvla.rollout_log import PolicyAttemptRecord, read_records
    from lerobot_scvla.sim.keyframe_tasks.codec import encode_keyframe
    from lerobot_scvla.sim.keyframe_tasks.keyframe_world import demonstrator_keyframes
    from lerobot_scvla.sim.keyframe_tasks.visuals import front_camera_matrices

    records = [r for r in read_records(log) if isinstance(r, PolicyAttemptRecord)]
    out: dict[str, object] = {}
    for task in TASK_NAMES:
        mine = [r for r in records if r.category == task]
        if not any(r.expert_calls for r in mine):
            continue
        _, ext = front_camera_matrices(image_size, task)
        grasps = [r for r in mine if r.decision.endswith(EXPERT_GRASP)]
        errors = []
        for r in grasps:
            plan = demonstrator_keyframes(task, r.scene_index)
            target = next(encode_keyframe(k, "camera", ext) for k in plan if k.label == "grasp")
            errors.append(float(np.linalg.norm(np.asarray(r.pose[:3]) - target[:3])))
        moved = [r.scores[GRASP_MOVE] for r in mine if GRASP_MOVE in r.scores]
        seconds = [c.seconds for r in mine for c in r.expert_calls]
        out[task] = {
            "grasps_placed": len(grasps),
            "no_grasp_found": sum(r.decision.endswith((NO_GRASP, NO_GRASP_FOUND)) for r in mine),
            "pulls_aimed": sum(r.decision.endswith(EXPERT_PULL) for r in mine),
            "no_pull_direction": sum(r.scores.get(PULL_AIMED) == 0.0 for r in mine),
            "grasp_moved_cm_median": round(100 * float(np.median(moved)), 1) if moved else None,
            "grasp_error_cm_median": round(100 * float(np.median(errors)), 1) if errors else None,
            "expert_seconds_median": round(float(np.median(seconds)), 3) if seconds else None,
        }
    return out


def _first_corrections(records: list, plans: dict) -> list[tuple[float, float]]:
    """The first correction of each episode: its rejected keyframe's and its own distance (m) to the target.

    The target is the demonstrator's keyframe the rejected one stood for (before an episode's first
    correction, a keyframe's index is its index in the demonstration). A correction the grasp expert placed
    is measured at its grasp (the keyframe after its pre-grasp).
    """
    import numpy as np

    from lerobot_scvla.policy.keyframe_grasping import EXPERT_PRE_GRASP
    from lerobot_scvla.rollout_log import CORRECTION

    by_key = {(r.scene_index, r.attempt): r for r in records}
    first: dict[int, object] = {}
    for r in sorted(records, key=lambda r: (r.scene_index, r.attempt)):
        if r.decision.startswith(CORRECTION):
            first.setdefault(r.scene_index, r)
    pairs = []
    for seed, r in first.items():
        rejected = by_key.get((seed, r.attempt - 1))
        if rejected is None or r.attempt - 1 >= len(plans[seed]):
            continue
        sent = by_key.get((seed, r.attempt + 1)) if r.decision.endswith(EXPERT_PRE_GRASP) else r
        if sent is None:
            continue
        target = plans[seed][r.attempt - 1][:3]
        pairs.append(tuple(float(np.linalg.norm(np.asarray(x.pose[:3]) - target)) for x in (rejected, sent)))
    return pairs


def held_out_detection(
    checkpoint: Path, trials: int, seed: int, image_size: int, out: Path, position_offset: tuple[float, float]
) -> dict:
    """Detection and cause of ``checkpoint`` on the fault dataset of the test scenes (figure_slow_system)."""
    sys.path.insert(0, str(Path(__file__).parent))
    from figure_slow_system import detection_accuracy

    root = build_keyframe_faults(
        BuildKeyframeFaultsConfig(split="test", episodes_per_task=trials, first_episode=seed,
                                  image_size=image_size, root=str(out / "faults_test"),
                                  repo_id=FAULTS_TEST_REPO_ID, position_offset=position_offset)
    )  # fmt: skip
    record = json.loads((root / "meta" / "scvla_build.json").read_text())
    figures = detection_accuracy(checkpoint, root, FAULTS_TEST_REPO_ID, limit=100_000)
    return {"test_faults": record["summary"], **figures}


def main(argv: list[str] | None = None) -> int:
    """Runs the chain; returns 0."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--demos", type=int, default=100, help="demonstrations per task (the paper: 100)")
    parser.add_argument("--trials", type=int, default=20, help="test scenes per task (the paper: 20)")
    parser.add_argument("--steps", type=int, default=1000, help="optimizer steps of every trained row")
    parser.add_argument("--batch_size", type=int, default=8)
    parser.add_argument("--image_size", type=int, default=96, help="the env's, the dataset's and SC-VLA's")
    parser.add_argument("--seed", type=int, default=0, help="lerobot-eval --seed (test scenes seed.. )")
    parser.add_argument("--output_dir", default="outputs/keyframe_tasks")
    parser.add_argument("--results_file", default=None)
    parser.add_argument("--slow", action="store_true", help="SC-VLA on the keyframe faults; + Fast+Slow")
    parser.add_argument("--max_corrections", type=int, default=3, help="the Fast + Slow row's, per episode")
    parser.add_argument("--experts", action="store_true",
                        help="also the Fast-then-Experts row (the grasp expert); with --slow, also "
                             "Fast + Slow with the grasp expert in its corrections")  # fmt: skip
    parser.add_argument("--detect_threshold", type=float, default=0.5,
                        help="the Fast + Slow rows' --policy.slow.detect_threshold")  # fmt: skip
    parser.add_argument("--reuse_checkpoints", action="store_true", help="rerun: keep trained checkpoints")
    parser.add_argument("--scvla_arg", action="append", default=[], help="a lerobot-train flag for SC-VLA")
    parser.add_argument("--fit_check", action="store_true",
                        help="also SC-VLA Fast on the first --trials training scenes (figures)")  # fmt: skip
    parser.add_argument(
        "--position_offset",
        type=_offset_range,
        default=POSITION_OFFSET,
        help="--slow: the position faults' range in m, MIN,MAX (train and test fault data)",
    )
    args = parser.parse_args(argv)
    prov = provenance()  # the commit the run starts from (the files are written hours later)
    start = time.time()
    out = Path(args.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    data = build_keyframe_demos(
        BuildKeyframeDemosConfig(
            episodes_per_task=args.demos, image_size=args.image_size, root=str(out / "demos"), repo_id=REPO_ID
        )  # fmt: skip
    )
    record = json.loads((data / "meta" / "scvla_build.json").read_text())
    print(f"demonstrations: {record['summary']} in {time.time() - t0:.0f} s")
    budget = f"{args.steps} steps, batch {args.batch_size}, {args.image_size} px"
    scvla_data, scvla_repo, trained_on, faults = data, REPO_ID, "the demonstrations", {}
    if args.slow:
        t0 = time.time()
        scvla_data, scvla_repo = build_keyframe_faults(
            BuildKeyframeFaultsConfig(episodes_per_task=args.demos, image_size=args.image_size,
                                      root=str(out / "faults"), repo_id=FAULTS_REPO_ID,
                                      position_offset=args.position_offset)
        ), FAULTS_REPO_ID  # fmt: skip
        faults = json.loads((scvla_data / "meta" / "scvla_build.json").read_text())
        lo, hi = (round(100 * v, 1) for v in args.position_offset)
        trained_on = f"the keyframe faults of the same seeds (position faults {lo:g}-{hi:g} cm)"
        print(f"keyframe faults: {faults['summary']} in {time.time() - t0:.0f} s")
    scvla_flags = ["--policy.type=scvla", f"--policy.image_size={args.image_size}", *args.scvla_arg]
    scvla, _ = train("scvla", scvla_flags, scvla_data, out, args.steps, args.batch_size, scvla_repo,
                     args.reuse_checkpoints)  # fmt: skip
    scvla_budget = ", ".join([budget, *args.scvla_arg])
    act, _ = train("act", ACT_ARGS, data, out, args.steps, args.batch_size, reuse=args.reuse_checkpoints)
    fast_log = out / "scvla_fast_rollout.jsonl"
    fast_log.unlink(missing_ok=True)
    fast_only = ["--policy.slow.max_corrections=0"]  # the policy's default checks every keyframe
    fast_args = [f"--policy.path={scvla}", f"--policy.rollout_log={fast_log}", *fast_only]
    fast = evaluate("scvla_fast", fast_args, out, args.trials, args.image_size, args.seed)
    fast.figures = rollout_figures(fast_log, fast.n_episodes, args.image_size)
    if args.fit_check:  # the same policy on the first training scenes: does it fit what it trained on?
        fit_log = out / "scvla_fast_train_scenes_rollout.jsonl"
        fit_log.unlink(missing_ok=True)
        fit_args = [f"--policy.path={scvla}", f"--policy.rollout_log={fit_log}", *fast_only]
        fit = evaluate("scvla_fast_train_scenes", fit_args, out, args.trials, args.image_size, 0, "train")
        fit_figures = rollout_figures(fit_log, fit.n_episodes, args.image_size)
        fast.figures["training_scenes"] = {"success": fit.success, "per_category": fit.per_category,
                                           **fit_figures}  # fmt: skip
    rows = [
        (evaluate("act", [f"--policy.path={act}"], out, args.trials, args.image_size, args.seed),
         {"policy": "LeRobot ACT (ResNet-18 from scratch), image + state", "budget": budget}),
        (fast, {"policy": f"SC-VLA fast (tiny backbone from scratch), {_fast_inputs(scvla)}, trained on "
                          f"{trained_on}", "budget": scvla_budget}),
    ]  # fmt: skip
    if args.slow:
        log = out / "scvla_fast_slow_rollout.jsonl"
        log.unlink(missing_ok=True)
        slow_args = [f"--policy.path={scvla}", f"--policy.slow.max_corrections={args.max_corrections}",
                     f"--policy.slow.detect_threshold={args.detect_threshold}"]  # fmt: skip
        run = evaluate("scvla_fast_slow", [*slow_args, f"--policy.rollout_log={log}"], out, args.trials,
                       args.image_size, args.seed)  # fmt: skip
        run.figures = rollout_figures(log, run.n_episodes, args.image_size, args.detect_threshold)
        detection = f"detection after every keyframe, P(yes) >= {args.detect_threshold:g} goes on"
        rows.append((run, {"policy": "the same checkpoint with the slow system after every keyframe",
                           "corrections": f"up to {args.max_corrections} per episode (model's own keyframe)",
                           "detection": detection, "budget": scvla_budget}))  # fmt: skip
    if args.slow and args.experts:
        log = out / "scvla_fast_slow_grasp_expert_rollout.jsonl"
        log.unlink(missing_ok=True)
        run = evaluate("scvla_fast_slow_grasp_expert",
                       [*slow_args, "--policy.experts.name=grasp", f"--policy.rollout_log={log}"], out,
                       args.trials, args.image_size, args.seed)  # fmt: skip
        run.figures = {**rollout_figures(log, run.n_episodes, args.image_size, args.detect_threshold),
                       "experts": expert_figures(log, args.image_size)}  # fmt: skip
        rows.append((run, {"policy": "the same checkpoint with the slow system after every keyframe; a "
                                     "correction that grasps is placed by the grasp expert",
                           "corrections": f"up to {args.max_corrections} per episode (the model's keyframe; "
                                          "a grasp: its orientation at the expert's contact point, the "
                                          "expert's pre-grasp and pull)",
                           "detection": detection,
                           "experts": "grasp (env depth: within 12 cm of the model's grasp)",
                           "budget": scvla_budget}))  # fmt: skip
    if args.experts:
        log = out / "scvla_fast_then_experts_rollout.jsonl"
        log.unlink(missing_ok=True)
        fte_args = [f"--policy.path={scvla}", "--policy.ablations.slow_system=fast_then_experts",
                    "--policy.experts.name=grasp", f"--policy.slow.max_corrections={args.max_corrections}",
                    f"--policy.rollout_log={log}"]  # fmt: skip
        run = evaluate("scvla_fast_then_experts", fte_args, out, args.trials, args.image_size, args.seed)
        run.figures = {**rollout_figures(log, run.n_episodes, args.image_size),
                       "experts": expert_figures(log, args.image_size)}  # fmt: skip
        rows.append((run, {"policy": "the same checkpoint's keyframes; each grasp it answers placed, and the "
                                     "pull after it aimed, by the grasp expert; no detection",
                           "experts": "grasp (env depth: a grasp within 12 cm of the fast one, its pre-grasp "
                                      "6 cm back; the pull 6 cm along the surface normal)",
                           "budget": scvla_budget}))  # fmt: skip
    rows.append(
        (evaluate("demonstrator", ["--policy.type=scvla_demonstrator"], out, args.trials, args.image_size,
                  args.seed),
         {"policy": "scripted demonstrator (privileged oracle)", "note": "reads the task's ground truth"})
    )  # fmt: skip
    names = {"act": "ACT", "scvla_fast": "SC-VLA Fast", "scvla_fast_slow": "SC-VLA Fast + Slow",
             "scvla_fast_slow_grasp_expert": "SC-VLA Fast + Slow, grasp expert",
             "scvla_fast_then_experts": "SC-VLA Fast-then-Experts",
             "demonstrator": "Demonstrator (oracle)"}  # fmt: skip
    runs = []
    for run, settings in rows:
        run.name, run.settings = names[run.name], settings
        runs.append(run)
    if args.results_file:
        prov["command"] = ["python", "examples/keyframe_tasks.py", *(sys.argv[1:] if argv is None else argv)]
        scenes = {
            "description": (
                f"SAPIEN analogs of the paper's RLBench tasks (not RLBench), {args.trials} test scenes "
                f"per task (sapien_keyframes test split, lerobot-eval --seed={args.seed}); trained on "
                f"{record['summary']} scripted demonstrations (train split)"
            ),
            "episodes": args.trials * len(TASK_NAMES),
            "columns": "per_category",
        }
        if args.slow:  # what SC-VLA trained on, per task (clean and faulty keyframes, lost, saved by a retry)
            scenes["training_faults"] = faults["per_task"]
        results = ResultsFile(title="Keyframe tasks", scenes=scenes, runs=runs, reference="ACT", **prov)
        print(f"results: {results.save(args.results_file)}")
        if args.slow:
            target = Path(args.results_file)
            target = target.with_name(f"{target.stem}_detection{target.suffix}")
            figures = held_out_detection(scvla, args.trials, args.seed, args.image_size, out,
                                         args.position_offset)  # fmt: skip
            target.write_text(json.dumps({**prov, **figures}, indent=1) + "\n")
            print(f"held-out detection: {target}")
    print(f"done in {time.time() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
