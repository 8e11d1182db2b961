"""Benchmark SC-VLA on a Hugging Face backbone: training step time, peak memory and decoding speed.

For a user with a GPU and a real model (bf16 base weights, float32 LoRA adapters)::

    python examples/benchmark_gpu.py --backbone=HuggingFaceTB/SmolVLM-256M-Instruct --device=cuda
        --torch_dtype=bfloat16 --batch_size=8 --image_size=384 --output_json=bench.json

and on the CPU with a tiny local model (how the tests run it; no download)::

    python -m lerobot_scvla.testing.hf_tiny qwen2_vl /tmp/tiny-qwen2-vl
    python examples/benchmark_gpu.py --backbone=/tmp/tiny-qwen2-vl --device=cpu --steps=3 --decode_samples=2

It builds the policy exactly as ``lerobot-train`` does (``make_policy`` + the SC-VLA processors) on a
synthetic SC-VLA dataset (or ``--dataset_root`` / ``--repo_id``), then measures in this process:

* training: seconds per optimizer step (forward, backward, gradient clipping, AdamW step over the trainable
  parameters; the first ``--warmup`` steps excluded), samples/s, peak memory (CUDA: ``max_memory_allocated``;
  CPU: the process's max RSS), trainable / total parameters;
* decoding: constrained decoding of the fast (pose) prompt: the prompt's forward pass (prefill) in ms, the
  answer's decode in ms, answer tokens/s (forced literal tokens included: each literal run is one forward
  pass) and generated tokens/s (the pose numbers chosen in the grammar), and the share of answers that parse.

Results print as a table and, with ``--output_json``, as JSON.
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import torch

from lerobot_scvla.policy.decoding import constrained_decode
from lerobot_scvla.policy.text import prompts

REPO_ID = "local/scvla_benchmark_gpu"


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def _peak_memory_mb(device: torch.device) -> float:
    if device.type == "cuda":
        return torch.cuda.max_memory_allocated(device) / 2**20
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: kilobytes


def _dataset(args: argparse.Namespace, work: Path):
    from lerobot_scvla.testing import build_synthetic_dataset
    from lerobot_scvla.video_decoding import open_dataset

    if args.dataset_root:
        return open_dataset(args.repo_id, root=args.dataset_root, depth_output_unit="m")
    root = work / "data"
    build_synthetic_dataset(
        root, REPO_ID, image_size=args.image_size, num_success=args.num_success, num_failure=4, seed=0
    )
    return open_dataset(REPO_ID, root=root, depth_output_unit="m")


def _policy(args: argparse.Namespace, ds):
    from lerobot.policies.factory import make_policy, make_pre_post_processors

    from lerobot_scvla.policy.configuration_blocks import AdaptersConfig, HFBackboneConfig
    from lerobot_scvla.policy.configuration_scvla import SCVLAConfig

    cfg = SCVLAConfig(
        device=args.device,
        push_to_hub=False,
        backbone=args.backbone,
        image_size=args.image_size,
        adapters=AdaptersConfig(rank=args.lora_rank, alpha=2.0 * args.lora_rank),
        hf=HFBackboneConfig(
            torch_dtype=args.torch_dtype,
            trust_remote_code=args.trust_remote_code,
            gradient_checkpointing=args.gradient_checkpointing,
        ),
    )
    policy = make_policy(cfg, ds_meta=ds.meta)
    pre, post = make_pre_post_processors(cfg, dataset_stats=ds.meta.stats)
    return policy, pre, post


def benchmark_training(args: argparse.Namespace, policy, pre, ds) -> dict[str, Any]:
    """Times ``--steps`` optimizer steps after ``--warmup`` untimed ones."""
    device = torch.device(args.device)
    params = policy.get_optim_params()
    optimizer = torch.optim.AdamW(params, lr=1e-4)
    loader = torch.utils.data.DataLoader(ds, batch_size=args.batch_size, shuffle=True, drop_last=False)
    batches = iter(loader)
    policy.train()
    times = []
    if device.type == "cuda":
        torch.cuda.reset_peak_memory_stats(device)
    for step in range(args.warmup + args.steps):
        try:
            raw = next(batches)
        except StopIteration:
            batches = iter(loader)
            raw = next(batches)
        batch = pre(raw)
        _sync(device)
        start = time.perf_counter()
        loss, _ = policy.forward(batch)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(params, 1.0)
        optimizer.step()
        optimizer.zero_grad(set_to_none=True)
        policy.update()
        _sync(device)
        if step >= args.warmup:
            times.append(time.perf_counter() - start)
    counts = policy.parameter_counts()
    step_s = statistics.median(times)
    return {
        "step_s": step_s,
        "samples_per_s": args.batch_size / step_s,
        "peak_memory_mb": _peak_memory_mb(device),
        "peak_memory_kind": "cuda_max_allocated" if device.type == "cuda" else "process_max_rss",
        "trainable_params": counts["trainable"],
        "total_params": counts["total"],
        "trainable_fraction": counts["trainable"] / counts["total"],
        "final_loss": float(loss.detach()),
    }


@torch.no_grad()
def benchmark_decoding(args: argparse.Namespace, policy, pre, ds) -> dict[str, Any]:
    """Constrained decoding of the fast prompt on ``--decode_samples`` frames."""
    device = torch.device(args.device)
    policy.eval()
    grammar = policy.grammars[prompts.FAST]
    prefill, decode, answer_tokens, generated, parsed = [], [], 0, 0, 0
    for i in range(args.decode_samples):
        batch = pre(torch.utils.data.default_collate([ds[i % len(ds)]]))
        text = batch["scvla.prompts"][0][prompts.FAST]["text"]
        images = policy.family_images(batch, prompts.FAST, 0) or []
        with policy.inference_weights():
            _sync(device)
            start = time.perf_counter()
            session = policy.backbone.start_session(images, policy.tokenizer.encode(text))
            _sync(device)
            mid = time.perf_counter()
            result = constrained_decode(session, grammar)
            _sync(device)
            end = time.perf_counter()
        prefill.append(mid - start)
        decode.append(end - mid)
        answer_tokens += len(result.ids)
        generated += result.generated_tokens
        parsed += int(result.parsed)
    total_decode = sum(decode)
    return {
        "samples": args.decode_samples,
        "prefill_ms": 1e3 * statistics.median(prefill),
        "decode_ms": 1e3 * statistics.median(decode),
        "answer_tokens_per_s": answer_tokens / total_decode,
        "generated_tokens_per_s": generated / total_decode,
        "answer_tokens": answer_tokens / args.decode_samples,
        "generated_tokens": generated / args.decode_samples,
        "parsed": parsed / args.decode_samples,
    }


def _device_name(device: torch.device) -> str:
    if device.type == "cuda":
        return torch.cuda.get_device_name(device)
    return f"CPU ({platform.processor() or platform.machine()}, {torch.get_num_threads()} threads)"


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Runs the benchmark; returns (and prints) the results."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backbone", required=True, help="a Hugging Face model id or a local model folder")
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--torch_dtype", default="auto", choices=("auto", "bfloat16", "float16", "float32"))
    parser.add_argument("--batch_size", type=int, default=8)
    parser.add_argument("--steps", type=int, default=20, help="timed optimizer steps")
    parser.add_argument("--warmup", type=int, default=2, help="untimed steps first")
    parser.add_argument("--decode_samples", type=int, default=8)
    parser.add_argument("--image_size", type=int, default=224, help="camera images are resized to this")
    parser.add_argument("--lora_rank", type=int, default=8)
    parser.add_argument("--num_success", type=int, default=24, help="synthetic dataset size (successes)")
    parser.add_argument("--gradient_checkpointing", action="store_true")
    parser.add_argument("--trust_remote_code", action="store_true")
    parser.add_argument(
        "--dataset_root", default="", help="an SC-VLA LeRobotDataset instead of synthetic data"
    )
    parser.add_argument("--repo_id", default=REPO_ID)
    parser.add_argument("--threads", type=int, default=0, help="CPU threads (0 = torch's default)")
    parser.add_argument("--output_json", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.threads > 0:
        torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    device = torch.device(args.device)
    with tempfile.TemporaryDirectory(prefix="scvla_bench_gpu_") as tmp:
        ds = _dataset(args, Path(tmp))
        policy, pre, _ = _policy(args, ds)
        train = benchmark_training(args, policy, pre, ds)
        decode = benchmark_decoding(args, policy, pre, ds)
    results = {
        "backbone": args.backbone,
        "model_type": getattr(policy.backbone, "model_type", "tiny"),
        "device": _device_name(device),
        "base_dtype": str(getattr(policy.backbone, "dtype", torch.float32)).removeprefix("torch."),
        "batch_size": args.batch_size,
        "image_size": args.image_size,
        "lora_rank": args.lora_rank,
        "gradient_checkpointing": args.gradient_checkpointing,
        "torch": torch.__version__,
        "train": train,
        "decode": decode,
    }
    print(f"SC-VLA benchmark: {args.backbone} ({results['model_type']}) on {results['device']}")
    print(f"base dtype {results['base_dtype']}, batch {args.batch_size}, images {args.image_size} px")
    header = ("step s", "samples/s", "peak MB", "trainable", "prefill ms", "decode ms", "answer tok/s",
              "gen tok/s", "parsed")  # fmt: skip
    row = (
        f"{train['step_s']:.3f}",
        f"{train['samples_per_s']:.1f}",
        f"{train['peak_memory_mb']:.0f}",
        f"{100 * train['trainable_fraction']:.3f}%",
        f"{decode['prefill_ms']:.1f}",
        f"{decode['decode_ms']:.1f}",
        f"{decode['answer_tokens_per_s']:.0f}",
        f"{decode['generated_tokens_per_s']:.0f}",
        f"{decode['parsed']:.2f}",
    )
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    print("| " + " | ".join(row) + " |")
    if args.output_json:
        args.output_json.write_text(json.dumps(results, indent=2))
    return results


if __name__ == "__main__":
    main(sys.argv[1:])
