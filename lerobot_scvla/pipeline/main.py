"""``scvla-demo``: the main job, on the embedded default (procedural SAPIEN objects, tiny model, CPU).

It runs the longest chain of stages that exists, in order: doctor -> render -> oracle -> build (a small
train split) -> experts (the learned position expert, and one per cross-fitting fold) -> relabel (the train
split's failures get the test-time experts' candidates, each from the fold expert that never saw its
object) -> train (SC-VLA, the constant pose, LeRobot's ACT) -> evaluate (lerobot-eval on held-out test
scenes: the baselines, the equal-budget baselines, fast and fast + slow) -> cpl (continuous policy
learning rounds) -> visualize (a Rerun recording of one episode).
Every size is a flag, e.g. ``scvla-demo --output_dir=outputs/demo --build.num_success=200
--train.steps=800`` or ``--stages='[doctor,render]'`` (a run of some stages uses the results of the stages
it does not run from an earlier run's ``summary.json`` in the same ``--output_dir``, e.g.
``--stages='[evaluate]' --evaluate.task=unseen`` evaluates its checkpoints again); ``--assets=<folder>``
runs every stage on PartNet-Mobility objects instead of the procedural ones (docs/partnet.md).

The console shows a line as each stage starts and ends, progress bars, the results table, each distinct
warning once and the final hints; everything else (library output, warnings, child processes, native output)
goes to ``<output_dir>/log.txt`` (:mod:`lerobot_scvla.pipeline.console`; ``--verbose=true`` also copies it all
to the console).
"""

import logging
import shlex
import sys
from dataclasses import dataclass, field
from pathlib import Path

import draccus

from lerobot_scvla.pipeline.console import console_session, echo, reported
from lerobot_scvla.pipeline.stage import RunContext, registered_stages, run_stages
from lerobot_scvla.pipeline.stages.build import BuildStageConfig
from lerobot_scvla.pipeline.stages.cpl import CPLStageConfig
from lerobot_scvla.pipeline.stages.doctor import DoctorStageConfig
from lerobot_scvla.pipeline.stages.evaluate import EvaluateStageConfig
from lerobot_scvla.pipeline.stages.experts import ExpertsStageConfig
from lerobot_scvla.pipeline.stages.oracle import OracleStageConfig
from lerobot_scvla.pipeline.stages.relabel import RelabelStageConfig
from lerobot_scvla.pipeline.stages.render import RenderStageConfig
from lerobot_scvla.pipeline.stages.train import TrainStageConfig
from lerobot_scvla.pipeline.stages.visualize import VisualizeStageConfig
from lerobot_scvla.scenes import PROCEDURAL, SceneFlags


@dataclass
class DemoConfig:
    """The main job's flags.

    Attributes:
        output_dir: where every stage writes (``<output_dir>/<stage>/``) and ``summary.json``.
        stages: the stages to run (default: all, in order).
        assets: ``procedural`` (the built-in generators) or a folder of PartNet-Mobility objects; every stage
            draws its scenes from it (render, oracle, build, evaluate, cpl, visualize). Name the folder's
            categories with ``--build.task`` (e.g. ``seen``: the seen categories the folder has).
        verbose: also print everything that goes to ``<output_dir>/log.txt`` on the console (library output,
            warnings, child processes); by default the console shows stage lines, progress bars, the results
            table, each distinct warning once and the final hints.
    """

    output_dir: Path = Path("outputs/demo")
    stages: list[str] = field(default_factory=lambda: [s.name for s in registered_stages()])
    assets: str = PROCEDURAL
    verbose: bool = False
    doctor: DoctorStageConfig = field(default_factory=DoctorStageConfig)
    render: RenderStageConfig = field(default_factory=RenderStageConfig)
    oracle: OracleStageConfig = field(default_factory=OracleStageConfig)
    build: BuildStageConfig = field(default_factory=BuildStageConfig)
    experts: ExpertsStageConfig = field(default_factory=ExpertsStageConfig)
    relabel: RelabelStageConfig = field(default_factory=RelabelStageConfig)
    train: TrainStageConfig = field(default_factory=TrainStageConfig)
    evaluate: EvaluateStageConfig = field(default_factory=EvaluateStageConfig)
    cpl: CPLStageConfig = field(default_factory=CPLStageConfig)
    visualize: VisualizeStageConfig = field(default_factory=VisualizeStageConfig)


@draccus.wrap()
def demo(cfg: DemoConfig) -> RunContext:
    """Runs the main job."""
    cfg.output_dir = Path(cfg.output_dir)
    SceneFlags(task="all", assets=cfg.assets)  # a bad --assets fails here, naming the flag, before any stage
    cfg.output_dir.mkdir(parents=True, exist_ok=True)
    log_path = cfg.output_dir / "log.txt"
    with console_session(log_path, verbose=cfg.verbose, name="scvla-demo"):
        logging.getLogger(__name__).info("scvla-demo %s", shlex.join(sys.argv[1:]))
        logging.getLogger(__name__).info("config:\n%s", draccus.dump(cfg))
        ctx = RunContext(cfg.output_dir, assets=cfg.assets)
        earlier = ctx.load_earlier_results(skip=cfg.stages)
        if earlier:
            echo(f"using the earlier run's {', '.join(earlier)} results ({cfg.output_dir / 'summary.json'})")
        ctx = run_stages(cfg, cfg.stages, ctx, log=echo)
        rrd = (ctx.results.get("visualize") or {}).get("rrd")
        if rrd:
            from lerobot_scvla.viz import how_to_open

            echo(f"open the recording: {how_to_open(rrd)}")
        echo(f"scvla-demo: done; summary in {cfg.output_dir / 'summary.json'}, full log in {log_path}")
    return ctx


def main() -> int:
    """Entry point of ``scvla-demo``: exit status 1 on a failure (shown on the console, traced in the log)."""
    try:
        demo()
    except KeyboardInterrupt as exc:
        if reported(exc):
            return 130
        raise
    except BaseException as exc:  # SystemExit included: the doctor stage stops a run with one
        if reported(exc):
            return 1
        raise
    return 0


if __name__ == "__main__":
    sys.exit(main())
