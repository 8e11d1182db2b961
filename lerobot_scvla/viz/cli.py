r"""``scvla-viz``: a dataset episode or an evaluated episode of a rollout log in Rerun (and as a PNG).

Examples::

    # an episode of a dataset (SC-VLA samples in 3-D; any other LeRobot dataset like lerobot-dataset-viz)
    scvla-viz --repo_id local/scvla_train --root data/scvla_train --episode_index 0
    # an episode of a lerobot-eval rollout log, saved as a recording and a picture
    scvla-viz --rollout_log eval/env.jsonl --policy_log eval/policy.jsonl --scene_index 3 \
        --mode save --output episode.rrd --png episode.png
    # on a machine without a display: serve it, then `rerun rerun+http://HOST:9876/proxy` elsewhere
    scvla-viz --rollout_log eval/env.jsonl --scene_index 3 --mode serve

Flags take underscores or hyphens (``--repo_id`` / ``--repo-id``), as LeRobot's own CLIs do.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from lerobot_scvla.camera import DEFAULT_IMAGE_SIZE
from lerobot_scvla.viz.recording import DEFAULT_GRPC_PORT, DEFAULT_WEB_PORT, MODES, how_to_open


def _flag(parser: argparse.ArgumentParser, name: str, **kwargs) -> None:
    names = [f"--{name}"] + ([f"--{name.replace('_', '-')}"] if "_" in name else [])
    parser.add_argument(*names, dest=name, **kwargs)


def build_parser() -> argparse.ArgumentParser:
    """The ``scvla-viz`` argument parser."""
    p = argparse.ArgumentParser(
        prog="scvla-viz",
        description="Show an SC-VLA (or any LeRobot) dataset episode, or an evaluated episode of a rollout "
        "log, in Rerun: camera images, depth as a point cloud under the camera, the affordance region, each "
        "attempt's pose as arrows, failure causes, expert candidates, prompts and answers, displacement.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=__doc__.split("Examples::", 1)[1] if __doc__ else None,
    )
    d = p.add_argument_group("dataset episode")
    _flag(d, "repo_id", help="the dataset's repo id (e.g. local/scvla_train or lerobot/pusht)")
    _flag(d, "root", type=Path, default=None, help="the dataset's local folder (default: the Hub cache)")
    _flag(d, "episode_index", type=int, default=0, help="the episode to show")
    _flag(d, "depth_unit", choices=("m", "mm"), default="m", help="the unit depth is loaded in")
    _flag(
        d,
        "seed",
        type=int,
        default=None,
        help="the scenes' seed, to regenerate the affordance (default: meta/scvla_build.json's, else 0)",
    )
    r = p.add_argument_group("rollout episode")
    _flag(r, "rollout_log", type=Path, default=None, help="the env's rollout log (--env.rollout_log)")
    _flag(r, "policy_log", type=Path, default=None, help="the policy's rollout log (--policy.rollout_log)")
    _flag(
        r, "scene_index", type=int, default=None, help="the episode's scene index (default: a corrected one)"
    )
    _flag(r, "category", default=None, help="the category, when the log holds the scene index in several")
    _flag(r, "image_size", type=int, default=DEFAULT_IMAGE_SIZE, help="the env's image size (not in the log)")
    _flag(r, "assets", default="procedural", help="the env's --env.assets (a PartNet-Mobility folder)")
    _flag(r, "split_file", default="", help="the env's --env.split_file (with a PartNet-Mobility folder)")
    _flag(r, "no_render", action="store_true", help="no SAPIEN rendering: geometry (ray-cast depth) only")
    o = p.add_argument_group("output")
    _flag(o, "mode", choices=MODES, default="spawn", help="spawn a viewer, save an .rrd, or serve it")
    _flag(o, "output", type=Path, default=None, help="the .rrd to write with --mode save")
    _flag(o, "png", type=Path, default=None, help="also write a PNG summary (matplotlib) there")
    _flag(o, "grpc_port", type=int, default=DEFAULT_GRPC_PORT, help="gRPC port of --mode serve")
    _flag(o, "web_port", type=int, default=DEFAULT_WEB_PORT, help="web viewer port of --mode serve")
    return p


def _default_output(args: argparse.Namespace) -> Path:
    if args.rollout_log is not None:
        cat = f"{args.category}_" if args.category else ""
        return Path(f"rollout_{cat}scene_{args.scene_index}.rrd")
    return Path(f"{args.repo_id.replace('/', '_')}_episode_{args.episode_index}.rrd")


def main(argv: list[str] | None = None) -> int:
    """Runs ``scvla-viz``; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(message)s")
    if (args.repo_id is None) == (args.rollout_log is None):
        parser.error("give either --repo_id (a dataset episode) or --rollout_log (a rollout episode)")
    if args.rollout_log is not None and args.scene_index is None:
        from lerobot_scvla.viz.log_rollout import RolloutLogError, pick_episode

        try:
            ep = pick_episode(args.rollout_log)
        except RolloutLogError as exc:
            print(f"scvla-viz: {exc}", file=sys.stderr)
            return 2
        args.scene_index, args.category = ep.scene_index, args.category or ep.category
        print(
            f"scvla-viz: showing {ep.category} scene {ep.scene_index} ({ep.attempts} attempt(s), "
            f"{'success' if ep.success else 'failure'}); pick another with --scene_index"
        )
    output = args.output or (_default_output(args) if args.mode == "save" else None)
    return _run(args, output)


def _run(args: argparse.Namespace, output: Path | None) -> int:
    from lerobot_scvla.viz.exports import load_dataset, record_dataset_episode
    from lerobot_scvla.viz.log_rollout import RolloutLogError, rollout_view
    from lerobot_scvla.viz.log_sample import (
        build_assets,
        build_seed,
        build_split_file,
        is_scvla_features,
        sample_view,
    )
    from lerobot_scvla.viz.recording import record_view
    from lerobot_scvla.viz.summary_png import plot_summary

    common = {"output": output, "grpc_port": args.grpc_port, "web_port": args.web_port}
    if args.rollout_log is not None:
        try:
            view = rollout_view(
                args.rollout_log,
                args.policy_log,
                args.scene_index,
                category=args.category,
                image_size=args.image_size,
                render=not args.no_render,
                assets=args.assets,
                split_file=args.split_file,
            )
        except RolloutLogError as exc:
            print(f"scvla-viz: {exc}", file=sys.stderr)
            return 2
        if args.png is not None:
            print(f"Wrote {plot_summary(view, args.png)}")
        record_view(view, args.mode, **common)
    else:
        dataset = load_dataset(args.repo_id, args.root, args.episode_index, args.depth_unit)
        if args.png is not None:  # before recording: --mode serve does not return
            if not is_scvla_features(dataset.features):
                print("scvla-viz: --png draws SC-VLA samples only; skipped.", file=sys.stderr)
            else:
                seed = args.seed if args.seed is not None else build_seed(dataset.root)
                view = sample_view(
                    dataset[len(dataset) - 1],
                    title=f"{args.repo_id} · episode {args.episode_index}",
                    seed=0 if seed is None else seed,
                    depth_unit=args.depth_unit,
                    assets=build_assets(dataset.root),
                    split_file=build_split_file(dataset.root),
                )
                print(f"Wrote {plot_summary(view, args.png)}")
        record_dataset_episode(dataset, args.mode, seed=args.seed, **common)
    if args.mode == "save" and output is not None:
        print(f"Saved {output}. Open it with: {how_to_open(output)}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
