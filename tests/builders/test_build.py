"""A small train split, built once: the schema, every cause, replay in the env, the build record."""

import json

import numpy as np
import pytest
import torch

from lerobot_scvla import keys, schema
from lerobot_scvla.categories import ALL_CATEGORIES
from lerobot_scvla.scenes import SPLITS, SceneKey
from lerobot_scvla.schema import ANSWERED_CAUSES, CandidateSource, FailureCause

pytestmark = pytest.mark.render


@pytest.fixture(scope="module")
def loaded(tiny_dataset):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset(tiny_dataset.repo_id, root=tiny_dataset.root, depth_output_unit="m")
    return ds, [ds[i] for i in range(len(ds))]


def scene_key(item, seed: int) -> SceneKey:
    return SceneKey(
        list(ALL_CATEGORIES)[int(item[keys.SCENE_CATEGORY])],
        SPLITS[int(item[keys.SCENE_SPLIT])],
        seed,
        int(item[keys.SCENE_INDEX]),
    )


def test_dataset_follows_the_schema(tiny_dataset, loaded):
    ds, items = loaded
    flags = tiny_dataset.flags
    size = flags["image_size"]
    expected = schema.dataset_features(size)
    for key, ft in expected.items():
        assert ds.meta.features[key]["dtype"] == ft["dtype"], key
        assert tuple(ds.meta.features[key]["shape"]) == tuple(ft["shape"]), key
    assert ds.meta.features[keys.DEPTH]["info"]["is_depth_map"] is True
    assert ds.meta.info.codebase_version == "v3.0" and not ds.meta.video_keys
    frames = flags["num_success"] + flags["num_failure"] * flags["corrections_per_failure"]
    assert len(ds) == ds.meta.total_episodes == frames  # one frame per episode
    item = items[0]
    assert item[keys.FRONT].shape == (3, size, size) and item[keys.DEPTH].shape == (1, size, size)
    assert 3.0 < float(item[keys.DEPTH].max()) < 10.0  # metres, not millimetres
    assert len(ds.meta.tasks) >= 2 and all(len(task.split()) >= 3 for task in ds.meta.tasks.index)


def test_successes_and_failures_of_every_cause(tiny_dataset, loaded):
    _, items = loaded
    flags = tiny_dataset.flags
    successes = [it for it in items if int(it[keys.FAILURE_ID]) < 0]
    assert len(successes) == flags["num_success"]
    for it in successes:
        assert int(it[keys.ATTEMPT_SUCCESS]) == 1 and int(it[keys.ATTEMPT_CAUSE]) == FailureCause.NONE
        assert torch.equal(it[keys.ATTEMPT_POSE], it[keys.ACTION])
        assert int(it[keys.CANDIDATE_MASK].sum()) == 0 and int(it[keys.CANDIDATE_INDEX]) == -1
        assert int(it[keys.CANDIDATE_SOURCE]) == CandidateSource.NONE
        assert float(it[keys.DISPLACEMENT]) > 0.1
    failures: dict[int, list] = {}
    for it in items:
        if int(it[keys.FAILURE_ID]) >= 0:
            failures.setdefault(int(it[keys.FAILURE_ID]), []).append(it)
    assert sorted(failures) == list(range(flags["num_failure"]))
    causes = set()
    for group in failures.values():
        assert [int(it[keys.CANDIDATE_INDEX]) for it in group] == list(
            range(flags["corrections_per_failure"])
        )
        first = group[0]
        causes.add(FailureCause(int(first[keys.ATTEMPT_CAUSE])))
        assert int(first[keys.ATTEMPT_SUCCESS]) == 0 and float(first[keys.DISPLACEMENT]) <= 0.1
        assert int(first[keys.CANDIDATE_SOURCE]) == CandidateSource.PRIVILEGED_NOISE
        assert int(first[keys.CANDIDATE_MASK].sum()) == schema.MAX_CANDIDATES
        assert torch.all(first[keys.CANDIDATE_SCORES][:-1] >= first[keys.CANDIDATE_SCORES][1:])
        for it in group[1:]:  # the frames of a failure differ only in k and the correction
            for key in (keys.ATTEMPT_POSE, keys.CANDIDATES, keys.FRONT, keys.END_STATE):
                assert torch.equal(it[key], first[key])
    assert set(ANSWERED_CAUSES) <= causes


def test_every_action_succeeds_and_every_failed_pose_fails_in_the_env(tiny_dataset, loaded):
    from lerobot_scvla.sim.labels import failure_cause
    from lerobot_scvla.sim.world import get_world

    _, items = loaded
    world = get_world(render=False)  # physics only is enough for replay
    seed = tiny_dataset.flags["seed"]
    for it in items:
        spec = world.load(scene_key(it, seed))
        assert world.execute(it[keys.ACTION].numpy().astype(np.float64)).success
        if int(it[keys.ATTEMPT_SUCCESS]) == 0:
            pose = it[keys.ATTEMPT_POSE].numpy().astype(np.float64)
            result = world.execute(pose)
            assert not result.success
            assert failure_cause(spec, pose, False) == int(it[keys.ATTEMPT_CAUSE])
            assert abs(result.displacement - float(it[keys.DISPLACEMENT])) < 1e-5


def test_stored_views_match_the_scene(tiny_dataset, loaded):
    from lerobot_scvla.sim.world import get_world

    _, items = loaded
    world = get_world(render=True, image_size=tiny_dataset.flags["image_size"])
    it = items[0]
    world.load(scene_key(it, tiny_dataset.flags["seed"]))
    obs = world.render()
    assert np.array_equal(np.round(it[keys.FRONT].numpy().transpose(1, 2, 0) * 255), obs.rgb)
    assert np.allclose(it[keys.INTRINSICS].numpy().reshape(3, 3), obs.intrinsics)
    assert np.allclose(it[keys.EXTRINSICS].numpy().reshape(3, 4), obs.extrinsics)
    assert int(it[keys.SCENE_SEED]) == tiny_dataset.flags["seed"]


def test_build_record_and_card(tiny_dataset):
    from dataset_builders.config import BuildDatasetConfig
    from lerobot_scvla.build_info import read_build_info

    info = read_build_info(tiny_dataset.root)
    cfg = BuildDatasetConfig(**tiny_dataset.flags)
    assert info["params_hash"] == cfg.params_hash() and info["candidate_source"] == "privileged_noise"
    assert info["stats"]["samples_success"] == 6 and info["stats"]["samples_failure"] == 6
    assert 0.0 < info["executed_candidate_success_rate"] <= 1.0
    card = (tiny_dataset.root / "README.md").read_text()
    for needle in (
        "Split:** `train`",
        "Categories:**",
        "Feedback source:** `privileged_noise`",
        "@misc{li_scvla",
    ):
        assert needle in card
    assert '"corrections_per_failure": 2' in card
    assert not (
        tiny_dataset.root.parent / (tiny_dataset.root.name + ".build")
    ).exists()  # work folder removed
    json.loads((tiny_dataset.root / "meta" / "stats.json").read_text())


def test_rebuilding_a_finished_build_is_a_no_op_and_other_flags_are_refused(tiny_dataset):
    from dataset_builders.build import build_dataset
    from dataset_builders.config import BuildDatasetConfig

    before = (tiny_dataset.root / "meta" / "info.json").stat().st_mtime_ns
    cfg = BuildDatasetConfig(**tiny_dataset.flags, root=str(tiny_dataset.root), num_workers=0, progress=False)
    assert build_dataset(cfg) == tiny_dataset.root
    assert (tiny_dataset.root / "meta" / "info.json").stat().st_mtime_ns == before
    other = BuildDatasetConfig(
        **{**tiny_dataset.flags, "seed": 1}, root=str(tiny_dataset.root), num_workers=0
    )
    with pytest.raises(FileExistsError, match="overwrite"):
        build_dataset(other)


def test_relabel_swaps_in_expert_candidates(tiny_dataset, tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from dataset_builders.relabel import RelabelConfig, relabel_dataset
    from lerobot_scvla.sim.world import get_world

    cfg = RelabelConfig(
        src_repo_id=tiny_dataset.repo_id,
        src_root=str(tiny_dataset.root),
        repo_id="local/scvla_tiny_relabelled",
        root=str(tmp_path / "relabelled"),
        experts="depth",
    )
    root = relabel_dataset(cfg)
    ds = LeRobotDataset(cfg.repo_id, root=root, depth_output_unit="m")
    world = get_world(render=False)
    sources = set()
    for i in range(len(ds)):
        it = ds[i]
        sources.add(int(it[keys.CANDIDATE_SOURCE]))
        world.load(scene_key(it, tiny_dataset.flags["seed"]))
        assert world.execute(it[keys.ACTION].numpy().astype(np.float64)).success
    assert sources == {CandidateSource.NONE, CandidateSource.LEARNED}
    info = json.loads((root / "meta" / "scvla_build.json").read_text())
    assert info["candidate_source"] == "learned" and info["relabel_stats"]["failures"] == 6


def test_merging_in_groups_gives_the_same_frames(tiny_dataset, tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from tests.builders.conftest import build_tiny_dataset

    grouped = build_tiny_dataset(tmp_path / "grouped", merge_group=2)  # 6 shards -> 3 groups -> 1
    a = LeRobotDataset(tiny_dataset.repo_id, root=tiny_dataset.root)
    b = LeRobotDataset(grouped.repo_id, root=grouped.root)
    assert len(a) == len(b)
    for i in range(len(a)):
        x, y = a[i], b[i]
        for key in x:
            assert torch.equal(x[key], y[key]) if isinstance(x[key], torch.Tensor) else x[key] == y[key]


def test_relabel_with_fold_experts_asks_each_failure_the_expert_of_its_fold(
    tiny_dataset, tmp_path, monkeypatch
):
    from dataset_builders import relabel
    from lerobot_scvla.experts.folds import scene_fold

    depth = relabel.policy_expert_provider("depth")
    calls: list[tuple[str, int]] = []

    def fold_expert(name: str, path: str = ""):
        assert name == "learned"

        def provide(ctx, n):
            calls.append((path, tuple(np.round(ctx.failed_pose, 5))))
            return depth(ctx, n)

        return provide

    monkeypatch.setattr(relabel, "policy_expert_provider", fold_expert)
    cfg = relabel.RelabelConfig(
        src_repo_id=tiny_dataset.repo_id,
        src_root=str(tiny_dataset.root),
        repo_id="local/scvla_tiny_cross_fit",
        root=str(tmp_path / "cross_fit"),
        experts="learned",
        fold_expert_paths=["fold0", "fold1"],
    )
    root = relabel.relabel_dataset(cfg)
    info = json.loads((root / "meta" / "scvla_build.json").read_text())
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    src = LeRobotDataset(tiny_dataset.repo_id, root=tiny_dataset.root)
    folds: dict[tuple[float, ...], int] = {}  # a failure's executed pose -> its scene's fold
    for i in range(len(src)):
        it = src[i]
        if int(it[keys.FAILURE_ID]) >= 0:
            pose = tuple(np.round(it[keys.ATTEMPT_POSE].numpy().astype(np.float32).reshape(9), 5))
            folds[pose] = scene_fold(scene_key(it, tiny_dataset.flags["seed"]), 2)
    assert len(folds) == 6  # one executed pose per failure
    assert len(calls) == info["relabel_stats"]["failures"] == 6
    for path, index in calls:
        assert path == f"fold{folds[index]}"
    cross = info["cross_fit"]
    assert cross["folds"] == 2 and sum(cross["failures_per_fold"]) == 6
    assert cross["failures_per_fold"] == [sum(1 for _, i in calls if folds[i] == f) for f in (0, 1)]


def test_relabel_config_checks_its_fold_experts():
    from dataset_builders.relabel import RelabelConfig

    with pytest.raises(ValueError, match="needs --experts=learned"):
        RelabelConfig(experts="depth", fold_expert_paths=["a", "b"])
    with pytest.raises(ValueError, match="not both"):
        RelabelConfig(experts="learned", expert_path="x", fold_expert_paths=["a", "b"])
    with pytest.raises(ValueError, match="at least 2"):
        RelabelConfig(experts="learned", fold_expert_paths=["a"])


def test_held_out_contact_places_agree_with_the_stored_causes(tiny_dataset, loaded):
    """figure_slow_system's places: every failure's scene regenerates, and its place matches its cause."""
    from lerobot_scvla.sim.contact_place import ON_REGION, PLACES
    from tests.conftest import load_example

    _, items = loaded
    place_of = load_example("figure_slow_system").ContactPlaces(tiny_dataset.root)
    failures = [it for it in items if int(it[keys.FAILURE_ID]) >= 0]
    assert failures
    for item in failures:
        cause = FailureCause(int(item[keys.ATTEMPT_CAUSE]))
        place = place_of(item)
        assert place["category"] == list(ALL_CATEGORIES)[int(item[keys.SCENE_CATEGORY])]
        assert place["place"] in PLACES
        if cause in (FailureCause.POSITION, FailureCause.BOTH):
            assert place["place"] != ON_REGION
        elif cause is FailureCause.ROTATION:
            assert place["place"] == ON_REGION
        assert (place["rotation_error_deg"] > 30.0) == (cause in (FailureCause.ROTATION, FailureCause.BOTH))
    moved = {**failures[0], keys.EXTRINSICS: failures[0][keys.EXTRINSICS] + 1.0}  # not this scene's camera
    assert place_of(moved) == {}
