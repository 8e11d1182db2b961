r"""The real-robot path on a simulated SO-101: teleop recording -> keyframes -> fine-tune -> offline eval.

A stand-in for 30 teleoperated demonstrations per task (paper, Section 4.3), with answers known:

1. ``record_so101_episodes``: a scripted teleoperator opens a drawer with the SO-101 in SAPIEN; the episodes
   are written as ``lerobot-record`` writes them (joints in LeRobot's degrees, AV1 front camera) with the
   camera's calibration;
2. ``scvla-build-keyframes`` with that calibration: one sample per keyframe, the 7-DoF action in the camera
   frame;
3. ``lerobot-train`` on the training episodes: SC-VLA fine-tuned from a simulation checkpoint with the fast
   prompt (``--policy.path``; LeRobot takes the 10-float action and its statistics from the keyframes), the
   same SC-VLA trained from scratch, and LeRobot's ACT, all at the same step budget;
4. ``scvla-eval-keyframes`` on the held-out episodes: position (cm), direction (degrees) and gripper errors
   per keyframe, beside the simulation checkpoint without fine-tuning and the training keyframes' mean.

Example (the demo's SC-VLA checkpoint)::

    python examples/so101_sim_keyframes.py --episodes=24 --held_out=4 --steps=1000 \
        --sim_checkpoint=outputs/demo/train/scvla/checkpoints/last/pretrained_model \
        --results_file=docs/results/so101_sim_keyframes.json
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

from dataset_builders.keyframes.build import build_keyframes
from dataset_builders.keyframes.config import BuildKeyframesConfig
from lerobot_scvla.policy.train import lerobot_train_executable
from lerobot_scvla.robot.keyframe_eval_cli import EvalKeyframesConfig, run
from lerobot_scvla.testing.so101_recording import record_so101_episodes
from lerobot_scvla.video_decoding import video_backend

REC_ID = "local/so101_sim_drawer"
KF_ID = "local/so101_sim_drawer_keyframes"


def _train(name: str, args: list[str], out: Path, steps: int, batch_size: int, log: Path) -> Path:
    cmd = [
        lerobot_train_executable(), *args, f"--output_dir={out}", f"--steps={steps}",
        f"--batch_size={batch_size}", "--policy.device=cpu", "--policy.push_to_hub=false",
        "--wandb.enable=false", "--num_workers=0", f"--log_freq={max(1, steps // 10)}",
        f"--save_freq={steps}",
        f"--dataset.video_backend={video_backend()}",
    ]  # fmt: skip
    start = time.time()
    with open(log, "w") as f:
        subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT, check=True)
    print(f"trained {name}: {steps} steps in {time.time() - start:.0f} s (log {log})")
    return out / "checkpoints" / "last" / "pretrained_model"


def main(argv: list[str] | None = None) -> int:
    """Runs the chain; returns 0."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--output_dir", default="outputs/so101_sim_keyframes")
    parser.add_argument("--episodes", type=int, default=24, help="recorded episodes")
    parser.add_argument("--held_out", type=int, default=4, help="the last episodes, held out for evaluation")
    parser.add_argument("--steps", type=int, default=1000, help="optimizer steps of every trained row")
    parser.add_argument("--batch_size", type=int, default=8)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sim_checkpoint", default=None, help="a simulation SC-VLA pretrained_model folder")
    parser.add_argument(
        "--ft_mode",
        default="full",
        help=(
            "--policy.adapters.finetune_mode of the fine-tune: full (the tiny backbone's language model and "
            "projector; better here, docs/robot.md) or adapters (LoRA only)"
        ),
    )
    parser.add_argument("--skip_act", action="store_true")
    parser.add_argument("--results_file", default=None)
    args = parser.parse_args(argv)
    out = Path(args.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    rec_root, kf_root = out / "recording", out / "keyframes"
    start = time.time()
    if not (rec_root / "meta" / "info.json").is_file():
        record_so101_episodes(rec_root, REC_ID, n_episodes=args.episodes, seed=args.seed)
    print(f"recorded {args.episodes} episodes in {time.time() - start:.0f} s")
    build_keyframes(
        BuildKeyframesConfig(
            repo_id=REC_ID,
            root=str(rec_root),
            output_repo_id=KF_ID,
            output_root=str(kf_root),
            camera_calibration=str(rec_root / "camera_calibration.json"),
            overwrite=True,
        )
    )
    train_eps = list(range(args.episodes - args.held_out))
    held_out = list(range(args.episodes - args.held_out, args.episodes))
    data = [
        f"--dataset.repo_id={KF_ID}",
        f"--dataset.root={kf_root}",
        f"--dataset.episodes={json.dumps(train_eps)}",
    ]
    rows: dict[str, str] = {}
    if args.sim_checkpoint:
        ft = [
            f"--policy.path={args.sim_checkpoint}",
            f"--policy.adapters.finetune_mode={args.ft_mode}",
            *data,
        ]
        rows[f"SC-VLA, simulation checkpoint fine-tuned ({args.ft_mode}, fast prompt)"] = str(
            _train("scvla_ft", ft, out / "scvla_ft", args.steps, args.batch_size, out / "scvla_ft.log")
        )
    rows["SC-VLA from scratch (tiny backbone)"] = str(
        _train("scvla_scratch", ["--policy.type=scvla", *data], out / "scvla_scratch", args.steps,
               args.batch_size, out / "scvla_scratch.log")
    )  # fmt: skip
    if not args.skip_act:
        act = [
            "--policy.type=act", "--policy.chunk_size=1", "--policy.n_action_steps=1",
            "--policy.use_vae=false", "--policy.pretrained_backbone_weights=null", *data,
        ]  # fmt: skip
        rows["LeRobot ACT (ResNet-18 from scratch)"] = str(
            _train("act", act, out / "act", args.steps, args.batch_size, out / "act.log")
        )
    if args.sim_checkpoint:
        rows["SC-VLA, simulation checkpoint without fine-tuning"] = args.sim_checkpoint
    description = (
        f"simulated SO-101 drawer opening (SAPIEN, scripted teleoperator, seed {args.seed}): "
        f"{len(train_eps)} training and {len(held_out)} held-out episodes, every trained row {args.steps} "
        f"steps at batch size {args.batch_size}"
    )
    run(
        EvalKeyframesConfig(
            repo_id=KF_ID,
            root=str(kf_root),
            episodes=held_out,
            policies=rows,
            results_file=args.results_file,
            description=description,
            mean_baseline_episodes=train_eps,
        ),
        command=["python", "examples/so101_sim_keyframes.py", *(sys.argv[1:] if argv is None else argv)],
    )
    print(f"done in {time.time() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
