"""Builder pieces that need no renderer: the config, the sample plan, candidates, the manifest, frames."""

import json
from collections import Counter

import draccus
import numpy as np
import pytest

from dataset_builders.candidates import privileged_candidates
from dataset_builders.config import SCENE_SLOTS, BuildDatasetConfig, CandidateNoiseConfig, SamplingConfig
from dataset_builders.jobs import FAILURE, SUCCESS, plan_job, sample_kind, shard_jobs, shard_range
from dataset_builders.shards import Manifest, ShardRecord, build_features, conform_frame, write_json_atomic
from lerobot_scvla.categories import ALL_CATEGORIES
from lerobot_scvla.pose import angle_deg
from lerobot_scvla.scenes import SceneKey
from lerobot_scvla.schema import MAX_CANDIDATES, CandidateSource, FailureCause, dataset_features
from lerobot_scvla.sim.labels import label_poses
from lerobot_scvla.sim.objects import PROCEDURAL_CATEGORIES
from lerobot_scvla.sim.oracle import oracle_pose
from lerobot_scvla.sim.spec import make_scene_spec


def small_cfg(**kw) -> BuildDatasetConfig:
    base = dict(num_success=10, num_failure=20, corrections_per_failure=2, image_size=32, shard_size=7)
    return BuildDatasetConfig(**{**base, **kw})


# ------------------------------------------------------------------------------------------------- config
def test_config_defaults_and_scene_flags():
    cfg = BuildDatasetConfig()
    assert (cfg.task, cfg.split, cfg.assets, cfg.seed) == ("seen", "train", "procedural", 0)
    assert cfg.image_size == 128 and cfg.corrections_per_failure == 4
    assert cfg.build_categories == [c for c in cfg.categories if c in PROCEDURAL_CATEGORIES]


def test_config_rejects_bad_values():
    missing = [c for c in ALL_CATEGORIES if c not in PROCEDURAL_CATEGORIES]
    if missing:  # while some categories have no generator yet
        with pytest.raises(ValueError, match="No procedural generator"):
            BuildDatasetConfig(task=missing[0])
    with pytest.raises(ValueError, match="no PartNet-Mobility object"):
        BuildDatasetConfig(assets="/")
    with pytest.raises(ValueError, match="split"):
        BuildDatasetConfig(split="val")
    with pytest.raises(ValueError, match="num_candidates"):
        BuildDatasetConfig(corrections_per_failure=MAX_CANDIDATES + 1)
    with pytest.raises(ValueError, match="rotation_error_deg"):
        BuildDatasetConfig(sampling=SamplingConfig(rotation_error_deg=(20.0, 40.0)))


def test_cli_flags_parse_with_draccus():
    cfg = draccus.parse(
        BuildDatasetConfig,
        args=[
            "--repo_id=me/x",
            "--task=Box,Laptop",
            "--split=test",
            "--seed=3",
            "--num_success=5",
            "--num_failure=7",
            "--corrections_per_failure=3",
            "--image_size=64",
            "--num_workers=2",
            "--push_to_hub=true",
            "--private=true",
            "--tags=[a,b]",
            "--candidates.position_noise=0.3",
            "--sampling.rotation_error_deg=[40,70]",
        ],
    )
    assert cfg.build_categories == ["Box", "Laptop"] and cfg.split == "test" and cfg.seed == 3
    assert (cfg.num_success, cfg.num_failure, cfg.corrections_per_failure) == (5, 7, 3)
    assert cfg.push_to_hub and cfg.private and cfg.tags == ["a", "b"]
    assert cfg.candidates.position_noise == 0.3 and tuple(cfg.sampling.rotation_error_deg) == (40, 70)


def test_params_hash_ignores_workers_and_paths():
    a = small_cfg(num_workers=0, root="/tmp/a", tags=["x"])
    b = small_cfg(num_workers=4, root="/tmp/b", push_to_hub=True)
    assert a.params_hash() == b.params_hash()
    assert a.params_hash() != small_cfg(seed=1).params_hash()
    assert a.params_hash() != small_cfg(shard_size=8).params_hash()


# --------------------------------------------------------------------------------------------------- plan
def test_successes_and_failures_interleave_evenly():
    kinds = [sample_kind(g, 10, 30) for g in range(30)]
    assert sorted(j for k, j in kinds if k == SUCCESS) == list(range(10))
    assert sorted(j for k, j in kinds if k == FAILURE) == list(range(20))
    first_half = [k for k, _ in kinds[:15]]
    assert first_half.count(SUCCESS) == 5


@pytest.mark.parametrize(
    "task", ["seen", "StorageFurniture,Box", "Box,Laptop,Microwave,TrashCan,Refrigerator"]
)
def test_plan_balances_categories_and_causes_and_never_shares_scenes(task):
    cfg = small_cfg(task=task, num_success=60, num_failure=180)
    jobs = [plan_job(cfg, g) for g in range(cfg.num_samples)]
    cats = cfg.build_categories
    fails = [j for j in jobs if j.kind == FAILURE]
    assert [j.ordinal for j in fails] == list(range(180))
    per_cat = Counter((j.category, j.target_cause) for j in fails)
    assert len(per_cat) == len(cats) * 3  # every category gets every answered cause
    assert set(Counter(j.target_cause for j in fails).values()) == {60}
    keys = [(j.category, j.scene_key(m).index) for j in jobs for m in range(SCENE_SLOTS)]
    assert len(keys) == len(set(keys))  # no two samples (or moves) share a scene


def test_shards_cover_the_samples_in_order():
    cfg = small_cfg()
    assert cfg.num_shards == 5
    covered = [g for s in range(cfg.num_shards) for g in shard_range(cfg, s)]
    assert covered == list(range(cfg.num_samples))
    assert [j.g for j in shard_jobs(cfg, 4)] == [28, 29]


def test_random_purposes_name_the_sample_and_try():
    job = plan_job(small_cfg(), 3)
    assert job.purpose(1, 2, "candidates") == f"{job.kind}/g3/m1/t2/candidates"
    a = job.scene_key().action_rng(job.purpose(0, 0)).random()
    b = job.scene_key().action_rng(job.purpose(0, 1)).random()
    assert a != b


# ------------------------------------------------------------------------------------------------ candidates
@pytest.mark.parametrize("cause", [FailureCause.POSITION, FailureCause.ROTATION, FailureCause.BOTH])
def test_privileged_candidates_follow_the_cause(cause):
    spec = make_scene_spec(SceneKey("StorageFurniture", "train", 0, 4), 64)
    failed = oracle_pose(spec)
    failed[3:6] += np.array([0.2, -0.1, 0.0])  # a slightly turned up direction
    cands = privileged_candidates(
        spec, failed, cause, spec.key.action_rng("test"), CandidateNoiseConfig(), n=MAX_CANDIDATES
    )
    assert cands.poses.shape == (MAX_CANDIDATES, 9) and cands.poses.dtype == np.float32
    assert cands.source == CandidateSource.PRIVILEGED_NOISE
    assert np.all(np.diff(cands.scores) <= 0) and np.all((cands.scores >= 0) & (cands.scores <= 1))
    up_failed = failed[3:6] / np.linalg.norm(failed[3:6])
    if cause == FailureCause.POSITION:
        assert np.allclose(cands.poses[:, 3:6], up_failed, atol=1e-5)  # rotation kept
    if cause == FailureCause.ROTATION:
        assert np.all(np.linalg.norm(cands.poses[:, :3] - failed[:3], axis=1) < 0.05)  # point kept
    if cause != FailureCause.POSITION:
        err = angle_deg(cands.poses[:, 3:6], -spec.target_normal_camera())
        assert np.median(err) < 45.0 and err.min() < 30.0  # |N(0, 30°)| around -normal
    padded, scores, mask = cands.padded()
    assert mask.sum() == MAX_CANDIDATES and padded.shape == (MAX_CANDIDATES, 9)


def test_candidate_noise_makes_some_but_not_all_candidates_right():
    """Geometric check of the calibration (the physics-verified fraction is measured by the benchmark)."""
    hits = []
    for i, cat in enumerate(PROCEDURAL_CATEGORIES):
        spec = make_scene_spec(SceneKey(cat, "train", 0, i), 64)
        failed = oracle_pose(spec)
        for cause in (FailureCause.POSITION, FailureCause.BOTH):
            cands = privileged_candidates(
                spec, failed, cause, spec.key.action_rng(cause.word), CandidateNoiseConfig()
            )
            hits.extend(label_poses(spec, cands.poses).expected_success.tolist())
    assert 0.2 < np.mean(hits) < 0.9


# --------------------------------------------------------------------------------------------- manifest
def test_manifest_resumes_only_finished_shards(tmp_path):
    cfg = small_cfg()
    man = Manifest.open(tmp_path, cfg.generation_params(), cfg.params_hash())
    (tmp_path / "shards" / "shard-00000").mkdir(parents=True)
    write_json_atomic(tmp_path / "shards" / "shard-00000" / "scvla_shard.json", {})
    man.mark_done(ShardRecord(0, (0, 7), 9, {"tries": 3}))
    (tmp_path / "shards" / "shard-00001").mkdir()  # renamed but not recorded: rebuilt
    (tmp_path / "tmp" / "shard-00002.123").mkdir(parents=True)  # in flight when killed
    again = Manifest.open(tmp_path, cfg.generation_params(), cfg.params_hash())
    assert sorted(again.shards) == [0] and again.total_stats() == {"tries": 3}
    assert not (tmp_path / "shards" / "shard-00001").exists() and not (tmp_path / "tmp").exists()
    assert json.loads((tmp_path / "manifest.json").read_text())["params_hash"] == cfg.params_hash()
    other = small_cfg(seed=5)
    with pytest.raises(FileExistsError, match="other generation parameters"):
        Manifest.open(tmp_path, other.generation_params(), other.params_hash())
    fresh = Manifest.open(tmp_path, other.generation_params(), other.params_hash(), discard=True)
    assert fresh.shards == {}


def test_conform_frame_follows_the_schema_shapes():
    cfg = small_cfg(state_placeholder=True)
    features = build_features(cfg)
    assert features.keys() - dataset_features(32).keys() == {"observation.state"}
    frame = {
        k: np.zeros(int(np.prod(v["shape"])), np.float32)
        for k, v in features.items()
        if k != "observation.state"
    }
    out = conform_frame(frame, features)
    assert out["observation.camera.intrinsics"].shape == (9,)
    assert out["observation.expert.candidates"].shape == (MAX_CANDIDATES * 9,)
    assert out["observation.state"].tolist() == [0.0]
