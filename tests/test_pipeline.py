"""The main job's stage machinery, and its render stage end to end."""

import json
import os
import subprocess
from pathlib import Path

import pytest

import lerobot_scvla.pipeline.stages  # noqa: F401  (registers the main job's stages)
from lerobot_scvla.pipeline.stage import RunContext, registered_stages, run_stages
from tests.conftest import venv_command

STAGES = [
    "doctor", "render", "oracle", "build", "experts", "relabel", "train", "evaluate", "cpl", "visualize"
]  # fmt: skip
"""The main job's stages, in run order."""


def test_stages_are_registered_in_order():
    names = [s.name for s in registered_stages()]
    assert names == STAGES


def test_unknown_stage_is_an_error(tmp_path):
    with pytest.raises(ValueError, match="Unknown stage"):
        run_stages(object(), ["nope"], RunContext(tmp_path))


def test_later_stages_name_what_they_need(tmp_path):
    from lerobot_scvla.pipeline.stages import cpl, evaluate, train, visualize

    ctx = RunContext(tmp_path)
    with pytest.raises(RuntimeError, match="build and train"):
        cpl.run(cpl.CPLStageConfig(), ctx)
    with pytest.raises(RuntimeError, match="build stage"):
        train.run(train.TrainStageConfig(), ctx)
    with pytest.raises(RuntimeError, match="build and train"):
        evaluate.run(evaluate.EvaluateStageConfig(), ctx)
    with pytest.raises(RuntimeError, match="fast \\+ slow rollout log"):
        visualize.run(visualize.VisualizeStageConfig(), ctx)


def test_a_run_of_some_stages_reads_the_others_from_the_earlier_summary(tmp_path):
    from lerobot_scvla.pipeline.stages.evaluate import EvaluateStageConfig

    ctx = RunContext(tmp_path)
    assert ctx.load_earlier_results(skip=["evaluate"]) == []  # no earlier run
    (tmp_path / "summary.json").write_text(json.dumps({"build": {"seed": 0}, "evaluate": {"old": 1}}))
    assert ctx.load_earlier_results(skip=["evaluate"]) == ["build"]
    assert ctx.results == {"build": {"seed": 0}}
    (tmp_path / "summary.json").write_text("{")
    with pytest.raises(ValueError, match="summary.json is not readable JSON"):
        RunContext(tmp_path).load_earlier_results(skip=[])
    assert EvaluateStageConfig(task="unseen").task == "unseen"
    with pytest.raises(ValueError, match="Unknown category 'Fridge'"):
        EvaluateStageConfig(task="Fridge")
    with pytest.raises(ValueError, match="scenes_per_category=-1"):
        EvaluateStageConfig(scenes_per_category=-1)


@pytest.mark.slow
def test_demo_runs_its_stages(tmp_path, render_device):
    from lerobot_scvla.sim.objects import PROCEDURAL_CATEGORIES

    cmd = [
        venv_command("scvla-demo"),
        f"--output_dir={tmp_path}",
        "--render.image_size=64",
        "--oracle.scenes=3",
        "--build.task=Box,Laptop",
        "--build.num_success=8",
        "--build.num_failure=4",
        "--build.corrections_per_failure=1",
        "--build.image_size=48",
        "--build.test_scenes=2",
        "--build.test_num_success=2",
        "--build.test_num_failure=1",
        "--train.steps=12",
        "--train.constant_steps=6",
        "--train.act_steps=4",
        "--train.batch_size=4",
        "--experts.steps=3",
        "--experts.batch_size=4",
        "--evaluate.max_corrections=1",
        "--cpl.per_category=1",
        "--cpl.samples_per_update=1",
        "--cpl.steps_per_update=2",
    ]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=1500)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary) == set(STAGES)
    assert (Path(summary["experts"]["expert_path"]) / "model.safetensors").is_file()
    from PIL import Image

    n = len(PROCEDURAL_CATEGORIES)
    cols, rows = min(n, 6), -(-n // 6)
    assert Image.open(tmp_path / "render" / "scenes.png").size == (64 * cols, rows * (14 + 128))
    assert summary["render"]["min_rgb_std"] > 2  # not blank (a pale object on a pale floor: ~4.6 at 64 px)
    assert summary["oracle"]["min_success"] >= 0.9

    # build -> train -> evaluate -> visualize: every policy trained by lerobot-train, scored by lerobot-eval.
    assert summary["build"]["train_frames"] == 8 + 4 and set(summary["build"]["categories"]) == {
        "Laptop",
        "Box",
    }
    # experts -> relabel -> train: failures relabelled by the fold experts; every policy trains on them.
    experts, relabelled = summary["experts"], summary["relabel"]
    assert len(experts["fold_expert_paths"]) == 2 and relabelled["folds"] == 2
    assert sum(relabelled["failures_per_fold"]) == relabelled["stats"]["failures"] == 4
    assert summary["train"]["dataset_root"] == relabelled["train_root"]
    assert summary["train"]["baselines_dataset_root"] == summary["build"]["train_root"]
    for name in ("scvla", "constant", "act"):
        assert (Path(summary["train"][name]["checkpoint"]) / "model.safetensors").is_file()
    runs = {k: v for k, v in summary["evaluate"].items() if isinstance(v, dict) and "success" in v}
    model, candidate = "SC-VLA fast+slow x1, model correction", "SC-VLA fast+slow x1, candidate correction"
    both_name = model + ", both experts"
    assert list(runs) == [
        "constant pose", "ACT (LeRobot)", "Experts (scvla_experts)", "SC-VLA fast",
        "Experts x2", "Fast x2", "Fast-then-Experts x2", model, both_name, candidate,
    ]  # fmt: skip
    slow, both = runs[model], runs[both_name]
    assert slow["expert"] == "learned" and slow["expert_calls_per_episode"] >= 0
    assert "fast" in slow["ms_per_decision"]
    # The same scenes, first attempts and diagnoses: asking both experts never makes fewer calls.
    assert both["expert_calls_per_episode"] >= slow["expert_calls_per_episode"]
    if both["expert_calls_per_episode"] > 0:
        by_expert = both["expert_calls_per_episode_by_expert"]
        assert by_expert["position"] == by_expert["rotation"]  # every query asks both
    for name, run in runs.items():
        assert run["n_episodes"] == 4 and set(run["per_category"]) == {"Laptop", "Box"}, name
        assert 0.0 <= run["success"] <= 1.0
    assert runs["SC-VLA fast"]["attempts_per_episode"] == 1.0
    for name in ("Experts x2", "Fast x2", "Fast-then-Experts x2", model, both_name, candidate):
        assert 1.0 <= runs[name]["attempts_per_episode"] <= 2.0, name
    # Fast-then-Experts: the fast pose, then candidates as they are; it never asks the detector or the cause.
    from lerobot_scvla.rollout_log import PolicyAttemptRecord, read_records

    records = [
        r
        for r in read_records(runs["Fast-then-Experts x2"]["policy_log"])
        if isinstance(r, PolicyAttemptRecord)
    ]
    assert records and {r.system for r in records} <= {"fast", "fast_then_experts", "stop"}
    assert not any({"detect", "cause"} & set(r.prompts) for r in records)
    from lerobot_scvla.results_file import ResultsFile

    results = ResultsFile.load(summary["evaluate"]["results_file"])
    assert [r.name for r in results.runs] == list(runs) and results.reference == "Experts x2"
    data = {r.name: r.settings.get("data") for r in results.runs}
    assert data["ACT (LeRobot)"] == data["constant pose"] == "build"
    assert data["SC-VLA fast"] == data[model] == "relabelled" and data["Experts x2"] is None
    for run in results.runs:
        assert len(run.episodes) == 4 and run.settings["attempts"] in (1, 2), run.name
        assert sum(e.success for e in run.episodes) == round(run.success * 4), run.name
    # cpl: round 0 (the base) and one round, its figures in rounds.json.
    rounds = summary["cpl"]["rounds"]
    assert [r["round"] for r in rounds] == [0, 1] and Path(summary["cpl"]["rounds_file"]).is_file()
    assert rounds[1]["samples_gained"] >= 0 and "test" in rounds[1]["eval"]
    assert "SC-VLA fast" in out.stdout and "constant pose" in out.stdout  # the table is printed
    rrd = Path(summary["visualize"]["rrd"])
    assert rrd.stat().st_size > 10_000 and Path(summary["visualize"]["png"]).is_file()
    assert f"rerun {rrd}" in out.stdout

    # The evaluate stage alone, on a category no policy was trained on: it reuses the run's checkpoints.
    again = subprocess.run(
        [venv_command("scvla-demo"), f"--output_dir={tmp_path}", "--stages=[evaluate]",
         "--evaluate.task=Microwave", "--evaluate.scenes_per_category=1", "--evaluate.max_corrections=0",
         f"--evaluate.results_file={tmp_path / 'unseen.json'}"],
        capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-3000:]
    assert "using the earlier run's doctor, render, oracle, build, experts, relabel, train" in again.stdout
    unseen = ResultsFile.load(tmp_path / "unseen.json")
    assert unseen.scenes["categories"] == ["Microwave"] and unseen.scenes["episodes"] == 1
    assert "categories no policy was trained on" in unseen.scenes["description"]
    assert [r.name for r in unseen.runs] == ["constant pose", "ACT (LeRobot)", "Experts (scvla_experts)",
                                             "SC-VLA fast"]  # fmt: skip
    after = json.loads((tmp_path / "summary.json").read_text())
    assert set(after) == set(STAGES) and after["build"] == summary["build"]


PARTNET_DEV = Path(__file__).resolve().parents[2] / "shared" / "partnet_dev"


@pytest.mark.slow
@pytest.mark.skipif(not PARTNET_DEV.is_dir(), reason=f"{PARTNET_DEV} (PartNet objects) is absent")
def test_demo_on_real_partnet_objects(tmp_path, render_device):
    """``scvla-demo --assets=<PartNet-Mobility folder>``: every stage on real objects, lerobot-eval included.

    The evaluate stage runs lerobot-eval with the SC-VLA checkpoint the train stage made on
    ``--env.assets=../shared/partnet_dev`` (read in place, never copied). The constant and ACT baselines are
    skipped (0 steps): they read the same images as SC-VLA, and test_demo_runs_its_stages covers them.
    """
    from lerobot_scvla.rollout_log import EnvAttemptRecord, read_records
    from lerobot_scvla.sim.partnet.cache import PARTNET_CACHE_ENV

    cmd = [
        venv_command("scvla-demo"),
        f"--output_dir={tmp_path / 'run'}",
        f"--assets={PARTNET_DEV}",
        "--render.image_size=48",
        "--oracle.scenes=2",
        "--build.task=StorageFurniture,Box",
        "--build.num_success=6",
        "--build.num_failure=3",
        "--build.corrections_per_failure=1",
        "--build.image_size=48",
        "--build.test_scenes=2",
        "--build.test_num_success=0",
        "--build.test_num_failure=0",
        "--train.steps=8",
        "--train.constant_steps=0",
        "--train.act_steps=0",
        "--train.batch_size=4",
        "--experts.steps=2",
        "--experts.batch_size=4",
        "--evaluate.max_corrections=1",
        "--evaluate.equal_budget=false",
        "--evaluate.compare_both_experts=false",
        "--evaluate.correct_with=[model]",
        "--cpl.per_category=1",
        "--cpl.samples_per_update=1",
        "--cpl.steps_per_update=2",
    ]
    env = {**os.environ, PARTNET_CACHE_ENV: str(tmp_path / "partnet_cache")}
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=1500, env=env)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert set(summary) == set(STAGES)
    assert summary["build"]["assets"] == str(PARTNET_DEV)
    assert set(summary["build"]["categories"]) == {"StorageFurniture", "Box"}
    assert summary["oracle"]["min_success"] >= 0.9 and "Door" in summary["oracle"]["per_category"]
    assert {k for k, v in summary["train"].items() if isinstance(v, dict)} == {"scvla"}
    relabelled = summary["relabel"]  # the fold experts relabel the real objects' failures too
    assert (
        relabelled["folds"] == 2 and sum(relabelled["failures_per_fold"]) == relabelled["stats"]["failures"]
    )
    assert summary["train"]["dataset_root"] == relabelled["train_root"]
    rows = [k for k, v in summary["evaluate"].items() if isinstance(v, dict) and "success" in v]
    assert rows == ["Experts (scvla_experts)", "SC-VLA fast", "SC-VLA fast+slow x1, model correction"]
    fast = summary["evaluate"]["SC-VLA fast"]
    assert fast["n_episodes"] == 4 and set(fast["per_category"]) == {"StorageFurniture", "Box"}
    records = [r for r in read_records(fast["env_log"]) if isinstance(r, EnvAttemptRecord)]
    tasks = {r.task for r in records}
    assert len(records) == 4 and tasks <= {"open the door", "open the drawer", "open the lid"}
    assert Path(summary["visualize"]["rrd"]).is_file()


def test_rows_run_in_parallel_keep_their_order_and_a_failure_stops_the_rest():
    import threading
    import time

    from lerobot_scvla.pipeline.stages.evaluate import _in_parallel

    running, peak, lock = [0], [0], threading.Lock()

    def work(i: int) -> int:
        with lock:
            running[0] += 1
            peak[0] = max(peak[0], running[0])
        time.sleep(0.05 * (3 - i % 3))  # later rows end first
        with lock:
            running[0] -= 1
        return i * i

    ended: list[int] = []
    assert _in_parallel(work, 6, 2, lambda i, r: ended.append(i)) == [0, 1, 4, 9, 16, 25]
    assert sorted(ended) == list(range(6)) and peak[0] == 2

    started: list[int] = []

    def fails(i: int) -> int:
        started.append(i)
        if i == 0:
            raise RuntimeError("lerobot-eval failed")
        time.sleep(0.2)
        return i

    with pytest.raises(RuntimeError, match="lerobot-eval failed"):
        _in_parallel(fails, 8, 2, lambda i, r: None)
    assert len(started) < 8  # the rows not yet started were cancelled


def test_experts_stage_names_the_fix_when_one_fold_holds_every_object(tmp_path, monkeypatch):
    from types import SimpleNamespace

    from lerobot_scvla.experts import position_data, train_position
    from lerobot_scvla.pipeline.stages import experts

    samples = [SimpleNamespace(fold=0, scene=("Box", "train", i)) for i in range(3)]
    monkeypatch.setattr(position_data, "load_position_samples", lambda *a, **k: samples)
    trained: list[int] = []

    def fake_train(cfg, samples=None, on_step=None):
        trained.append(len(samples))
        return train_position.TrainResult(Path(cfg.output_dir), 1.0, 0.5, {}, 0.0)

    monkeypatch.setattr(train_position, "train_position_expert", fake_train)
    ctx = RunContext(tmp_path, results={"build": {"train_repo_id": "local/x", "train_root": str(tmp_path)}})
    with pytest.raises(ValueError, match=r"fold 0.*--experts\.folds=0"):
        experts.run(experts.ExpertsStageConfig(steps=2, folds=2), ctx)
    assert trained == [3]  # the test-time expert trained on every scene; fold 0's expert had none
    with pytest.raises(ValueError, match="experts.folds=1"):
        experts.ExpertsStageConfig(folds=1)
