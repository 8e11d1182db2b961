r"""Faulty keyframes on the five keyframe tasks: which faults cost a keyframe its sub-goal, and the episode.

For every task, every demonstrator keyframe and every fault (``position``, ``rotation``, ``gripper``;
:mod:`lerobot_scvla.sim.keyframe_tasks.faults`), on ``--seeds`` training scenes (physics only, no render
device): the demonstration runs up to the keyframe, the keyframe runs with the fault, the simulator reads
its sub-goal (:mod:`lerobot_scvla.sim.keyframe_tasks.subgoals`), and the demonstrator's remaining keyframes
run on to see whether the uncorrected fault costs the episode. The counts are what a builder of keyframe
failure samples can expect, per keyframe and fault. Example (what docs/keyframe_tasks.md reports)::

    python examples/keyframe_faults.py --seeds=20 --results_file=docs/results/keyframe_faults.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

from lerobot_scvla.results_file import provenance
from lerobot_scvla.sim.keyframe_tasks.faults import KeyframeFault, run_with_fault
from lerobot_scvla.sim.keyframe_tasks.keyframe_world import KeyframeWorld, demonstrator_keyframes
from lerobot_scvla.sim.keyframe_tasks.subgoals import keyframe_role
from lerobot_scvla.sim.keyframe_tasks.tasks import TASK_NAMES


def main(argv: list[str] | None = None) -> int:
    """Runs every (task, keyframe, fault, seed) and writes the counts; returns 0."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=20, help="training scenes (task seeds 0..n-1) per cell")
    parser.add_argument("--results_file", default=None)
    args = parser.parse_args(argv)
    prov = provenance()
    world = KeyframeWorld(render=False)
    start = time.time()
    rows = []
    for task in TASK_NAMES:
        labels = [kf.label for kf in demonstrator_keyframes(task, 0)]
        for index, label in enumerate(labels):
            for fault in KeyframeFault:
                counts: Counter[str] = Counter()
                for seed in range(args.seeds):
                    rng = np.random.default_rng([seed, index, list(KeyframeFault).index(fault)])
                    s = run_with_fault(world, task, seed, index, fault, rng, continue_demo=True)
                    counts["subgoal_missed"] += s.failed
                    counts["episode_lost"] += not s.rest_succeeds
                    counts["both"] += s.failed and not s.rest_succeeds
                rows.append({"task": task, "index": index, "keyframe": label, "role": keyframe_role(label),
                             "fault": fault.value, "n": args.seeds, **counts})  # fmt: skip
                print(f"{task:<17} {label:<13} {fault.value:<9} sub-goal missed {counts['subgoal_missed']:>2}"
                      f" / {args.seeds}, episode lost {counts['episode_lost']:>2}", flush=True)  # fmt: skip
    seconds = time.time() - start
    print(f"done in {seconds:.0f} s")
    if args.results_file:
        prov["command"] = ["python", "examples/keyframe_faults.py", *(sys.argv[1:] if argv is None else argv)]
        record = {**prov, "seeds": args.seeds, "seconds": round(seconds, 1), "rows": rows}
        Path(args.results_file).write_text(json.dumps(record, indent=1) + "\n")
        print(f"results: {args.results_file}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
