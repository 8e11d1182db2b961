"""Benchmark SC-VLA's default backbone on this machine, with ACT trained in the same run for reference.

Prints (and optionally writes as JSON):

* training: samples/s and peak memory (max RSS of a fresh process running LeRobot's update step: forward,
  backward, gradient clipping, optimizer, scheduler, ``update()``) of SC-VLA's default config and of ACT
  (``chunk_size=1``, the front image only, no pretrained ResNet weights: offline; ``use_vae=false``) on the
  same dataset, batch size and loop. LeRobot 0.6.1's ACT reads ``observation.state`` even without a state
  input, so the benchmark feeds it a constant one;
* decoding, with the SC-VLA model just trained (600 steps by default, enough on the synthetic data for its
  free generation to produce whole answers): milliseconds (the prompt's forward pass included) and
  generated tokens per pose, constrained decoding (literals forced, numbers chosen in the grammar) against
  free greedy generation of the same model, and how often each parses.

Usage::

    python examples/benchmark_policy.py                       # a synthetic dataset (128 px) in a temp folder
    python examples/benchmark_policy.py --dataset_root=outputs/data/train --repo_id=local/scvla_train
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch

from lerobot_scvla import keys
from lerobot_scvla.policy.decoding import constrained_decode, free_decode
from lerobot_scvla.policy.text import prompts
from lerobot_scvla.policy.train import offline_env

_MAXRSS_WRAPPER = (
    "import resource, subprocess, sys; "
    "rc = subprocess.call(sys.argv[1:]); "
    "print('MAXRSS_KB', resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, flush=True); "
    "sys.exit(rc)"
)


def run_measured(cmd: list[str]) -> tuple[int, str, float, float]:
    """Runs ``cmd``; returns (exit code, log, wall seconds, peak RSS in MB)."""
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", _MAXRSS_WRAPPER, *cmd], capture_output=True, text=True, env=offline_env()
    )
    wall = time.perf_counter() - start
    log = proc.stdout + proc.stderr
    kb = next((float(ln.split()[1]) for ln in log.splitlines() if ln.startswith("MAXRSS_KB")), 0.0)
    return proc.returncode, log, wall, kb / 1024


def _policy_and_processors(policy_type: str, ds):
    from lerobot.configs import FeatureType, PolicyFeature
    from lerobot.policies.act.configuration_act import ACTConfig
    from lerobot.policies.factory import make_policy, make_pre_post_processors

    from lerobot_scvla.policy.configuration_scvla import SCVLAConfig

    stats = dict(ds.meta.stats)
    if policy_type == "act":
        size = ds.meta.features[keys.FRONT]["shape"][:2]
        cfg = ACTConfig(
            device="cpu",
            push_to_hub=False,
            chunk_size=1,
            n_action_steps=1,
            pretrained_backbone_weights=None,
            use_vae=False,
            input_features={
                keys.FRONT: PolicyFeature(FeatureType.VISUAL, (3, *size)),
                "observation.state": PolicyFeature(FeatureType.STATE, (1,)),
            },
        )
        stats["observation.state"] = {
            k: [v] for k, v in {"mean": 0.0, "std": 1.0, "min": 0.0, "max": 1.0}.items()
        }
    elif policy_type == "scvla":
        cfg = SCVLAConfig(device="cpu", push_to_hub=False)
    else:
        raise ValueError(f"Unknown policy {policy_type!r}.")
    policy = make_policy(cfg, ds_meta=ds.meta)
    pre, post = make_pre_post_processors(cfg, dataset_stats=stats)
    return cfg, policy, pre, post


def train_worker(policy_type: str, root: Path, repo_id: str, steps: int, batch_size: int, out: Path) -> dict:
    """LeRobot's update step, ``steps`` times, in this process; saves the SC-VLA policy to ``out``."""
    from lerobot_scvla.video_decoding import open_dataset

    torch.manual_seed(0)
    ds = open_dataset(repo_id, root=root, depth_output_unit="m")
    cfg, policy, pre, post = _policy_and_processors(policy_type, ds)
    if cfg.action_delta_indices is not None:  # ACT trains on action chunks (with action_is_pad)
        from lerobot.datasets.factory import resolve_delta_timestamps

        delta = resolve_delta_timestamps(cfg, ds.meta)
        ds = open_dataset(repo_id, root=root, depth_output_unit="m", delta_timestamps=delta)
    optimizer = cfg.get_optimizer_preset().build(policy.get_optim_params())
    sched_cfg = cfg.get_scheduler_preset()
    scheduler = sched_cfg.build(optimizer, steps) if sched_cfg is not None else None
    clip = cfg.get_optimizer_preset().grad_clip_norm
    loader = torch.utils.data.DataLoader(ds, batch_size=batch_size, shuffle=True, drop_last=True)
    policy.train()
    times, losses, it = [], [], iter(loader)
    for _ in range(steps):
        try:
            batch = next(it)
        except StopIteration:
            it = iter(loader)
            batch = next(it)
        start = time.perf_counter()
        if policy_type == "act":
            batch["observation.state"] = torch.zeros(batch["action"].shape[0], 1)
        batch = pre(batch)
        loss, _ = policy.forward(batch)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), clip)
        optimizer.step()
        optimizer.zero_grad()
        if scheduler is not None:
            scheduler.step()
        if hasattr(policy, "update"):
            policy.update()
        times.append(time.perf_counter() - start)
        losses.append(float(loss.detach()))
    if policy_type == "scvla":
        policy.save_pretrained(out)
        pre.save_pretrained(out)
        post.save_pretrained(out)
    warm = times[min(5, len(times) - 1) :]
    k = max(1, min(10, len(losses) // 5))
    return {
        "policy": policy_type,
        "samples_per_s": batch_size / statistics.median(warm),
        "step_ms": 1000 * statistics.median(warm),
        "first_loss": statistics.mean(losses[:k]),
        "last_loss": statistics.mean(losses[-k:]),
        "trainable_params": sum(p.numel() for p in policy.parameters() if p.requires_grad),
        "total_params": sum(p.numel() for p in policy.parameters()),
    }


def train_stats(policy_type: str, args: argparse.Namespace, root: Path, out: Path, steps: int) -> dict:
    """Runs :func:`train_worker` in a fresh process (so each policy has its own peak memory)."""
    cmd = [
        sys.executable, str(Path(__file__).resolve()), f"--_worker={policy_type}", f"--dataset_root={root}",
        f"--repo_id={args.repo_id}", f"--steps={steps}", f"--batch_size={args.batch_size}",
        f"--work_dir={out}",
    ]  # fmt: skip
    rc, log, wall, rss = run_measured(cmd)
    line = next((ln for ln in log.splitlines() if ln.startswith("WORKER_RESULT ")), None)
    if rc != 0 or line is None:
        raise RuntimeError(f"{policy_type} training failed:\n{log[-3000:]}")
    result = json.loads(line.removeprefix("WORKER_RESULT "))
    result.update(peak_rss_mb=rss, wall_s=wall)
    return result


def decode_stats(checkpoint: Path, root: Path, repo_id: str, samples: int, max_new_tokens: int) -> dict:
    """Fast-prompt decoding, constrained vs free, on ``samples`` frames (batch size 1)."""
    from lerobot.policies.factory import make_pre_post_processors

    from lerobot_scvla.policy.modeling_scvla import SCVLAPolicy
    from lerobot_scvla.video_decoding import open_dataset

    policy = SCVLAPolicy.from_pretrained(checkpoint)
    pre, _ = make_pre_post_processors(policy.config, pretrained_path=str(checkpoint))
    ds = open_dataset(repo_id, root=root, depth_output_unit="m")
    out: dict[str, dict[str, list[float]]] = {"constrained": {}, "free": {}}
    for i in range(min(samples, len(ds))):
        item = ds[i]
        obs = {
            keys.FRONT: item[keys.FRONT][None],
            keys.OBS_ATTEMPT_INDEX: torch.zeros(1, 1),
            "task": [item["task"]],
        }
        batch = pre(obs)
        text = batch["scvla.prompts"][0][prompts.FAST]["text"]
        images = [(prompts.FRONT_IMAGE, batch[keys.FRONT][0])]
        ids = policy.tokenizer.encode(text)
        for mode in ("constrained", "free"):
            with torch.no_grad():
                start = time.perf_counter()
                session = policy.backbone.start_session(images, ids)
                if mode == "constrained":
                    result = constrained_decode(session, policy.grammars[prompts.FAST])
                else:
                    result = free_decode(session, policy.tokenizer, prompts.POSE_GRAMMAR, max_new_tokens)
                ms = (time.perf_counter() - start) * 1000
            rec = out[mode]
            rec.setdefault("ms", []).append(ms)
            rec.setdefault("generated_tokens", []).append(result.generated_tokens)
            rec.setdefault("forward_passes", []).append(result.forward_passes + 1)
            rec.setdefault("parsed", []).append(float(result.parsed))
    return {mode: {k: statistics.mean(v) for k, v in rec.items()} for mode, rec in out.items()}


def report(results: dict, root: Path, batch_size: int) -> None:
    """Prints the results as two tables."""
    print(f"\nSC-VLA default backbone on CPU ({results['torch_threads']} threads), dataset {root}")
    print(f"{'decoding (fast prompt)':<24}{'ms/pose':>10}{'gen. tokens':>13}{'fwd passes':>12}{'parsed':>8}")
    for mode, rec in results["decode"].items():
        print(
            f"{mode:<24}{rec['ms']:>10.1f}{rec['generated_tokens']:>13.1f}{rec['forward_passes']:>12.1f}"
            f"{rec['parsed']:>8.0%}"
        )
    head = f"training (batch {batch_size})"
    # The samples/s are medians of steady-state steps; the loss pair is over the first / last steps run.
    print(f"\n{head:<24}{'samples/s':>10}{'peak RSS MB':>13}{'trainable / total':>22}{'loss first→last':>18}")
    for rec in results["train"]:
        loss = f"{rec['first_loss']:.2f}→{rec['last_loss']:.2f}"
        params = f"{rec['trainable_params'] / 1e6:.2f}M / {rec['total_params'] / 1e6:.2f}M"
        print(
            f"{rec['policy']:<24}{rec['samples_per_s']:>10.1f}{rec['peak_rss_mb']:>13.0f}{params:>22}{loss:>18}"
        )


def main(argv: list[str] | None = None) -> dict:
    """Runs the benchmark; returns the results."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--dataset_root", type=Path, default=None, help="an SC-VLA LeRobotDataset folder")
    parser.add_argument("--repo_id", default="local/scvla_benchmark")
    parser.add_argument("--image_size", type=int, default=128, help="synthetic dataset image size")
    parser.add_argument("--steps", type=int, default=600, help="SC-VLA training steps (then decoding)")
    parser.add_argument("--act_steps", type=int, default=60, help="ACT training steps (throughput only)")
    parser.add_argument("--batch_size", type=int, default=8)
    parser.add_argument("--decode_samples", type=int, default=10)
    parser.add_argument("--max_new_tokens", type=int, default=96)
    parser.add_argument("--skip_act", action="store_true")
    parser.add_argument("--output_json", type=Path, default=None)
    parser.add_argument("--work_dir", type=Path, default=None, help="where runs go (default: a temp folder)")
    parser.add_argument("--_worker", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args._worker:
        result = train_worker(
            args._worker, args.dataset_root, args.repo_id, args.steps, args.batch_size, args.work_dir
        )
        print("WORKER_RESULT " + json.dumps(result), flush=True)
        return result

    work = args.work_dir or Path(tempfile.mkdtemp(prefix="scvla_bench_"))
    work.mkdir(parents=True, exist_ok=True)
    root = args.dataset_root
    if root is None:
        from lerobot_scvla.testing import build_synthetic_dataset

        root = work / "dataset"
        if not root.exists():
            build_synthetic_dataset(
                root, args.repo_id, image_size=args.image_size, num_success=48, num_failure=24
            )

    stamp = time.strftime("%Y%m%d-%H%M%S")
    results: dict = {"device": "cpu", "torch_threads": torch.get_num_threads(), "steps": args.steps}
    results["act_steps"] = args.act_steps
    ckpt = work / f"scvla_{stamp}"
    results["train"] = [train_stats("scvla", args, root, ckpt, args.steps)]
    if not args.skip_act:
        results["train"].append(train_stats("act", args, root, work / f"act_{stamp}", args.act_steps))
    results["decode"] = decode_stats(ckpt, root, args.repo_id, args.decode_samples, args.max_new_tokens)
    report(results, root, args.batch_size)
    if args.output_json:
        args.output_json.write_text(json.dumps(results, indent=2))
    return results


if __name__ == "__main__":
    main()
