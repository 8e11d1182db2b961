r"""The slow system's figures (paper Section 4.3 / Table 1), at a stated scale, for one SC-VLA checkpoint.

Prints, and writes as JSON with ``--output_json``:

1. detection and cause accuracy per cause (with the cause's confusion matrix) on held-out failures (and
   detection on held-out successes) of a test-split dataset from ``scvla-build-dataset --split=test``
   (paper: detection position 0.98, rotation 0.89, both 0.84);
2. with ``lerobot-eval`` on seen and unseen categories: Fast, Fast+Slow (success after 1, 2, 3, 5 corrections,
   read from one run of ``--policy.slow.max_corrections=5``), and the fair baseline Fast x(n+1) (the fast
   system sampled again with the same attempt budget, ``--policy.ablations.slow_system=fast_resample``),
   optionally the
   oracle-gated ablation (``--oracle_gated``);
3. expert calls per episode: the adaptive slow system (only the experts the cause calls for) against always
   asking both (``--policy.ablations.expert_selection=both``);
4. time per decision: the slow system's per correction beside the fast system's per pose.

Example (the demo's checkpoint and its held-out test split)::

    python examples/figure_slow_system.py \\
        --checkpoint=outputs/demo/train/scvla/checkpoints/last/pretrained_model \\
        --test_root=outputs/demo/build/test --test_repo_id=local/scvla_demo_test --episodes=10
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path
from typing import Any

from lerobot_scvla import keys
from lerobot_scvla.eval_runner import EnvFlags, EvalResult, format_table, run_lerobot_eval
from lerobot_scvla.held_out_tables import training_summary
from lerobot_scvla.policy.text import prompts
from lerobot_scvla.results_file import provenance
from lerobot_scvla.rollout_log import EnvAttemptRecord, read_records
from lerobot_scvla.schema import FailureCause

CORRECTION_COUNTS = (1, 2, 3, 5)


THRESHOLDS = (0.5, 0.6, 0.7, 0.8, 0.9, 0.95)


def roc_auc(positives: list[float], negatives: list[float]) -> float:
    """The probability that a random positive scores above a random negative (ties count half)."""
    if not positives or not negatives:
        return float("nan")
    wins = sum((p > n) + 0.5 * (p == n) for p in positives for n in negatives)
    return wins / (len(positives) * len(negatives))


def detection_figures(p_yes: dict[str, list[float]], threshold: float) -> dict[str, Any]:
    """Detection accuracy per true cause at ``threshold``, the AUC and a threshold sweep, from P("done")."""
    successes = p_yes.get(FailureCause.NONE.word, [])
    failures = [p for k, v in p_yes.items() if k != FailureCause.NONE.word for p in v]

    def accuracy(key: str, t: float) -> float:
        v = p_yes[key]
        right = sum((p >= t) if key == FailureCause.NONE.word else (p < t) for p in v)
        return round(right / len(v), 3)

    return {
        "threshold": threshold,
        "detection": {k: accuracy(k, threshold) for k in p_yes if p_yes[k]},
        "detection_n": {k: len(v) for k, v in p_yes.items()},
        "auc_done_vs_failed": round(roc_auc(successes, failures), 3),
        "sweep": {
            str(t): {k: accuracy(k, t) for k in p_yes if p_yes[k]} for t in sorted({*THRESHOLDS, threshold})
        },
    }


def detection_accuracy(
    checkpoint: Path, root: Path, repo_id: str, limit: int, threshold: float | None = None
) -> dict[str, Any]:
    """Detection (yes / no) and cause accuracy of the checkpoint on a held-out dataset, per true cause.

    Each failure is asked once (a failure's correction frames share its attempt). Detection is reported at
    ``threshold`` (the checkpoint's ``detect_threshold`` when ``None``) and swept over :data:`THRESHOLDS`. A
    keyframe checkpoint (7-DoF action) on a keyframe fault dataset is asked its keyframe prompts (can the
    task still finish; position, rotation or gripper). Each answered failure is also listed
    (``cause_answers``) with where its executed contact lay (:class:`ContactPlaces`), so the cause's errors
    can be read by place.
    """
    import torch
    from lerobot.policies.factory import make_pre_post_processors

    from lerobot_scvla.policy.modeling_scvla import SCVLAPolicy
    from lerobot_scvla.video_decoding import open_dataset

    policy = SCVLAPolicy.from_pretrained(checkpoint)
    policy.eval()
    pre, _ = make_pre_post_processors(policy.config, pretrained_path=str(checkpoint))
    ds = open_dataset(repo_id, root=root, depth_output_unit="m")
    seen_failures: set[int] = set()
    causes = prompts.answered_causes(policy.config.with_gripper)
    corrections = KeyframeCorrections() if policy.config.with_gripper else None
    p_yes: dict[str, list[float]] = {c.word: [] for c in (FailureCause.NONE, *causes)}
    cause_right = Counter()
    cause_n = Counter()
    confusion: Counter[tuple[str, str]] = Counter()
    place_of = ContactPlaces(root) if not policy.config.with_gripper else (lambda item: {})
    answers: list[dict[str, Any]] = []
    for i in range(len(ds)):
        item = ds[i]
        fid = int(item[keys.FAILURE_ID])
        if fid >= 0:
            if fid in seen_failures:
                continue
            seen_failures.add(fid)
        truth = FailureCause(int(item[keys.ATTEMPT_CAUSE]))
        key = truth.word
        if len(p_yes.setdefault(key, [])) >= limit:
            continue
        batch = pre(torch.utils.data.default_collate([item]))
        obs = policy.slow_observation(batch, 0, attempt=1)
        policy.slow_system.begin()
        with policy.inference_weights():
            p_yes[key].append(policy.slow_system.p_done(obs, obs.executed_pose))
            if truth in causes:
                answer = policy.slow_system.cause(obs, obs.executed_pose)
                cause_n[key] += 1
                cause_right[key] += int(answer is truth)
                confusion[key, answer.word] += 1
                answers.append({"failure_id": fid, "cause": key, "answer": answer.word, **place_of(item)})
                if corrections is not None and fid >= 0:
                    corrections.add(key, policy.slow_system, obs, answer, item[keys.ACTION].numpy())
    out = detection_figures(p_yes, policy.config.slow.detect_threshold if threshold is None else threshold)
    out["cause"] = {k: round(cause_right[k] / n, 3) for k, n in cause_n.items()}
    out["cause_n"] = dict(cause_n)
    words = [c.word for c in causes]
    out["cause_confusion"] = {t: {a: confusion[t, a] for a in words} for t in words if cause_n[t]}
    out["cause_answers"] = answers
    if corrections is not None:
        out["correction"] = corrections.figures()
    return out


class ContactPlaces:
    """Where each held-out failure's executed contact lay (:mod:`lerobot_scvla.sim.contact_place`).

    The scene is drawn again from the frame's scene key and the dataset's build record
    (:func:`~lerobot_scvla.viz.log_sample.regenerate_scene`, pure geometry); a frame whose scene does not
    regenerate its camera (another seed or asset source), or a keyframe fault
    without a scene key, gets no place.
    """

    def __init__(self, root: Path) -> None:
        from lerobot_scvla.viz.log_sample import build_assets, build_seed, build_split_file

        self.seed = build_seed(root)
        self.assets = build_assets(root)
        self.split_file = build_split_file(root)

    def __call__(self, item: Any) -> dict[str, Any]:
        """``{"category", "place", "edge_px", "rotation_error_deg"}`` of a frame, ``{}`` if unknown."""
        import numpy as np

        from lerobot_scvla.sim.contact_place import contact_place
        from lerobot_scvla.viz.log_sample import regenerate_scene, scene_key_of
        from lerobot_scvla.viz.views import CameraFrame

        key = scene_key_of(item, -1 if self.seed is None else self.seed)
        if key is None or key.seed < 0 or keys.EXTRINSICS not in item or keys.INTRINSICS not in item:
            return {}
        front = item[keys.FRONT]  # (3, H, W)
        cam = CameraFrame(
            intrinsics=np.asarray(item[keys.INTRINSICS], dtype=np.float64).reshape(3, 3),
            extrinsics=np.asarray(item[keys.EXTRINSICS], dtype=np.float64).reshape(3, 4),
            width=int(front.shape[-1]),
            height=int(front.shape[-2]),
        )
        spec, _ = regenerate_scene(key, cam, assets=self.assets, split_file=self.split_file)
        if spec is None:
            return {}
        place = contact_place(spec, np.asarray(item[keys.ATTEMPT_POSE], dtype=np.float64))
        edge = None if np.isnan(place.edge_px) else round(place.edge_px, 2)
        return {
            "category": key.category,
            "place": place.place,
            "edge_px": edge,
            "rotation_error_deg": round(place.rotation_error_deg, 2),
        }


class KeyframeCorrections:
    """How far the model's corrected keyframes land from the demonstrator's, beside the failed keyframes.

    Asked once per held-out lost failure with the cause the model answered (as in the closed loop), on the
    views before and after the failed keyframe.
    """

    def __init__(self) -> None:
        self.failed: dict[str, list[float]] = {}
        self.corrected: dict[str, list[float]] = {}
        self.gripper_right: dict[str, list[bool]] = {}

    def add(self, key: str, system: Any, obs: Any, cause: FailureCause, target: Any) -> None:
        """Corrects the failure ``obs`` holds (true cause ``key``); ``target`` is the raw 10-float action."""
        import numpy as np

        action = system.correct_keyframe(obs, obs.executed_pose, cause)
        point = obs.normalizer.unnormalize(np.asarray(action[: len(obs.executed_pose)]))[:3]
        self.failed.setdefault(key, []).append(float(np.linalg.norm(obs.executed_pose[:3] - target[:3])))
        self.corrected.setdefault(key, []).append(float(np.linalg.norm(point - target[:3])))
        self.gripper_right.setdefault(key, []).append(bool(action[-1] > 0) == bool(target[-1] > 0.5))

    def figures(self) -> dict[str, dict[str, float]]:
        """Per true cause: failures, median point errors (cm), share closer, gripper right.

        ``failed_cm_median`` / ``corrected_cm_median``: how far the failed and the corrected keyframes' points
        are from the demonstrator's; ``closer``: the share of corrections nearer than the failed keyframe.
        """
        import numpy as np

        out = {}
        for key, failed in self.failed.items():
            corrected = self.corrected[key]
            out[key] = {
                "n": len(failed),
                "failed_cm_median": round(100 * float(np.median(failed)), 1),
                "corrected_cm_median": round(100 * float(np.median(corrected)), 1),
                "closer": round(float(np.mean(np.array(corrected) < np.array(failed))), 3),
                "gripper_right": round(float(np.mean(self.gripper_right[key])), 3),
            }
        return out


def success_by_corrections(env_log: Path, counts: tuple[int, ...] = CORRECTION_COUNTS) -> dict[int, float]:
    """Success within ``k`` corrections (attempt index ``<= k``), from one env rollout log."""
    first_success: dict[tuple[str, int], int | None] = {}
    for r in read_records(env_log):
        if not isinstance(r, EnvAttemptRecord):
            continue
        key = (r.category, r.scene_index)
        first_success.setdefault(key, None)
        if r.success and first_success[key] is None:
            first_success[key] = r.attempt
    n = max(1, len(first_success))
    return {
        k: round(sum(1 for a in first_success.values() if a is not None and a <= k) / n, 4)
        for k in (0, *counts)
    }


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Runs every figure and returns them."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--checkpoint", type=Path, required=True, help="an SC-VLA pretrained_model folder")
    parser.add_argument(
        "--test_root", type=Path, default=None, help="a test-split dataset (detection figures)"
    )
    parser.add_argument("--test_repo_id", default="local/scvla_test")
    parser.add_argument("--detection_limit", type=int, default=200, help="frames per cause for detection")
    parser.add_argument("--seen", default="StorageFurniture,Refrigerator,Microwave,Laptop,Box,TrashCan")
    parser.add_argument("--unseen", default="unseen")
    parser.add_argument("--episodes", type=int, default=10, help="test scenes per category")
    parser.add_argument("--image_size", type=int, default=96)
    parser.add_argument("--expert", default="depth", help="depth | learned (with --expert_path)")
    parser.add_argument("--expert_path", default="", help="the learned experts' folder")
    parser.add_argument("--correct_with", default="model", help="model | candidate")
    parser.add_argument(
        "--detect_threshold", type=float, default=None, help="P(done) to stop (default: the checkpoint's)"
    )
    parser.add_argument("--detection_only", action="store_true", help="only the held-out detection figures")
    parser.add_argument(
        "--no_both_experts", action="store_true", help="skip the always-ask-both-experts comparison run"
    )
    parser.add_argument("--fast_resample_corrections", type=int, default=3)
    parser.add_argument("--oracle_gated", action="store_true", help="also run the oracle-gated ablation")
    parser.add_argument("--work_dir", type=Path, default=Path("outputs/figure_slow_system"))
    parser.add_argument("--output_json", type=Path, default=None)
    args = parser.parse_args(argv)

    results: dict[str, Any] = {"checkpoint": str(args.checkpoint), "episodes_per_category": args.episodes}
    results.update(provenance())  # the command line, commit, lock and versions
    results["training"] = training_summary(args.checkpoint)  # what the checkpoint learned from
    if args.test_root is not None:
        held = detection_accuracy(
            args.checkpoint, args.test_root, args.test_repo_id, args.detection_limit, args.detect_threshold
        )
        results["held_out"] = held
        print(f"held-out frames by true cause: {held['detection_n']}")
        print(f"detection accuracy by true cause at P(done) >= {held['threshold']}:", held["detection"])
        print(f"AUC of P(done), successes vs failures: {held['auc_done_vs_failed']}")
        for t, acc in held["sweep"].items():
            print(f"  threshold {t}: {acc}")
        print("held-out cause accuracy:", held["cause"])
        print("cause confusion (true -> answered):", held["cause_confusion"])
        if "correction" in held:
            print("keyframe corrections vs the failed keyframes (cm, by true cause):", held["correction"])
        if args.detection_only:
            if args.output_json:
                args.output_json.write_text(json.dumps(results, indent=2))
            return results
    work = args.work_dir
    work.mkdir(parents=True, exist_ok=True)
    base = [f"--policy.path={args.checkpoint}", "--policy.device=cpu", f"--policy.experts.name={args.expert}"]
    base += [f"--policy.ablations.correct_with={args.correct_with}"]
    if args.detect_threshold is not None:
        base.append(f"--policy.slow.detect_threshold={args.detect_threshold}")
    if args.expert_path:
        base.append(f"--policy.experts.path={args.expert_path}")
    n_max = max(CORRECTION_COUNTS)
    for split_name, task in (("seen", args.seen), ("unseen", args.unseen)):
        env1 = EnvFlags(task=task, max_attempts=1, image_size=args.image_size)
        env_slow = EnvFlags(task=task, max_attempts=n_max + 1, image_size=args.image_size)
        n_fr = args.fast_resample_corrections
        env_fr = EnvFlags(task=task, max_attempts=n_fr + 1, image_size=args.image_size)
        runs: list[EvalResult] = []
        fast = [*base, "--policy.slow.max_corrections=0"]
        runs.append(run_lerobot_eval("Fast", fast, env1, args.episodes, work / f"{split_name}_fast"))
        slow = run_lerobot_eval(
            f"Fast+Slow x{n_max}", [*base, f"--policy.slow.max_corrections={n_max}"],
            env_slow, args.episodes, work / f"{split_name}_slow", policy_log=True,
        )  # fmt: skip
        slow.extra["success_within_corrections"] = success_by_corrections(slow.env_log)
        runs.append(slow)
        both = None
        if not args.no_both_experts:
            both = run_lerobot_eval(
                f"Fast+Slow x{n_max} (both experts)",
                [*base, f"--policy.slow.max_corrections={n_max}", "--policy.ablations.expert_selection=both"],
                env_slow, args.episodes, work / f"{split_name}_slow_both", policy_log=True,
            )  # fmt: skip
            runs.append(both)
        runs.append(
            run_lerobot_eval(
                f"Fast x{n_fr + 1}",
                [
                    *base,
                    "--policy.ablations.slow_system=fast_resample",
                    f"--policy.slow.max_corrections={n_fr}",
                ],
                env_fr, args.episodes, work / f"{split_name}_fast_resample",
            )
        )  # fmt: skip
        if args.oracle_gated:
            env_or = EnvFlags(
                task=task, max_attempts=n_max + 1, image_size=args.image_size, oracle_labels=True
            )
            runs.append(
                run_lerobot_eval(
                    f"Fast+Slow x{n_max} (oracle-gated)",
                    [
                        *base,
                        "--policy.ablations.slow_system=oracle_gated",
                        f"--policy.slow.max_corrections={n_max}",
                    ],
                    env_or, args.episodes, work / f"{split_name}_oracle_gated",
                )
            )  # fmt: skip
        print(f"\n{split_name} ({task}), {args.episodes} test scenes per category")
        print(format_table(runs))
        print("Fast+Slow success within k corrections:", slow.extra["success_within_corrections"])
        print(f"expert calls per episode (adaptive): {slow.extra['expert_calls_per_episode']} "
              f"{slow.extra['expert_calls_per_episode_by_expert']}; "
              f"ms per decision: {slow.extra['ms_per_decision']}")  # fmt: skip
        print(f"detection after the policy's own failures: {slow.extra['detection_after_failures']}")
        if both is not None:
            print(f"expert calls per episode (always both): {both.extra['expert_calls_per_episode']} "
                  f"{both.extra['expert_calls_per_episode_by_expert']}")  # fmt: skip
        results[split_name] = {r.name: r.summary() for r in runs}
    if args.output_json:
        args.output_json.write_text(json.dumps(results, indent=2))
    return results


if __name__ == "__main__":
    main(sys.argv[1:])
