"""The loader on the real PartNet-Mobility objects of ``../shared/partnet_dev`` (skipped where it is absent).

Those objects are third-party research data (PROVENANCE.md there): the tests read them in place, or through
symlinks, and never copy them.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import pytest

from lerobot_scvla.categories import ALL_CATEGORIES
from lerobot_scvla.scenes import SceneKey
from lerobot_scvla.sim.oracle import oracle_pose
from lerobot_scvla.sim.partnet import PartNetError, PartNetWarning, load_partnet_object
from lerobot_scvla.sim.partnet.catalog import build_catalog, format_catalog
from lerobot_scvla.sim.partnet.cli import main as index_main
from lerobot_scvla.sim.partnet.meshes import read_obj_vertices
from lerobot_scvla.sim.partnet.urdf import read_meta

DEV = Path(__file__).resolve().parents[3] / "shared" / "partnet_dev"
pytestmark = pytest.mark.skipif(
    not DEV.is_dir(), reason=f"{DEV} (the real PartNet-Mobility development objects) is absent"
)
REJECTED = {"100809": "a push button"}
"""The one benchmark object the loader rejects, and why (a Remote: its only moving parts are push buttons)."""
OTHER = {"101450": "Fan", "101773": "Oven", "102145": "CoffeeMachine", "7179": "Oven"}


def _objects() -> list[str]:
    return sorted(p.name for p in DEV.iterdir() if p.is_dir()) if DEV.is_dir() else []


def _single(tmp_path: Path, model_id: str) -> Path:
    """A folder holding only a symlink to one dev object (no copy)."""
    root = tmp_path / f"only_{model_id}"
    root.mkdir()
    (root / model_id).symlink_to(DEV / model_id)
    return root


@pytest.fixture(scope="module")
def loaded() -> dict[str, object]:
    out: dict[str, object] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PartNetWarning)
        for model_id in _objects():
            t0 = time.perf_counter()
            try:
                out[model_id] = (load_partnet_object(DEV / model_id), time.perf_counter() - t0)
            except PartNetError as exc:
                out[model_id] = (exc, time.perf_counter() - t0)
    return out


def test_benchmark_objects_load_fast_and_at_most_one_in_ten_is_rejected(loaded):
    benchmark = [m for m in _objects() if read_meta(DEV / m)[0] in ALL_CATEGORIES]
    assert len(benchmark) == 11
    rejected = {m: str(loaded[m][0]) for m in benchmark if isinstance(loaded[m][0], PartNetError)}
    assert set(rejected) == set(REJECTED) and len(rejected) <= len(benchmark) / 10
    for m, why in REJECTED.items():
        assert why in rejected[m]
    for m in benchmark:
        assert loaded[m][1] < 30.0, f"{m} took {loaded[m][1]:.1f} s to load"
    for m, cat in OTHER.items():
        assert isinstance(loaded[m][0], PartNetError) and f"model_cat={cat!r} is not one of" in str(
            loaded[m][0]
        )


def test_the_hang_is_gone_big_microwave_loads(loaded):
    obj, seconds = loaded["7128"]
    assert not isinstance(obj, PartNetError), obj
    assert [p.task for p in obj.description.parts] == ["open the door"]
    assert "push button" in obj.excluded["link_1"] and "continuous joint" in obj.excluded["link_2"]
    assert read_obj_vertices(DEV / "7128" / "textured_objs" / "original-45.obj")[0].shape[0] > 5000
    assert seconds < 30.0


def test_targets_follow_semantics_and_lids_lift(loaded):
    tasks = {
        m: sorted({p.task for p in o.description.parts})
        for m, (o, _) in loaded.items()
        if not isinstance(o, PartNetError)
    }
    assert tasks["45146"] == ["open the door", "open the drawer"]
    assert tasks["100015"] == tasks["101305"] == tasks["3763"] == ["lift the lid"]
    assert tasks["9128"] == tasks["10797"] == ["open the door"]
    assert tasks["47645"] == ["open the lid"]
    for m, (o, _) in loaded.items():
        if not isinstance(o, PartNetError):
            assert all(p.region for p in o.description.parts), m


def test_catalog_and_console_command(tmp_path, capsys):
    entries = build_catalog(DEV, {}, progress=False)
    text = format_catalog(entries)
    assert "Remote: 0 / 1 usable" in text and "StorageFurniture: 2 / 2 usable" in text
    assert "Oven (not a benchmark category): 0 / 2 usable" in text
    assert index_main([str(DEV), "--category_map", "Oven=Microwave", "--no_progress"]) == 0
    out = capsys.readouterr().out
    assert "Microwave: 3 / 3 usable" in out and "total: 12 / 15 usable" in out
    assert index_main([str(DEV), "--category_map", "Oven=Toaster2"]) == 2


@pytest.mark.slow
@pytest.mark.parametrize("model_id", [m for m in _objects() if m not in REJECTED and m not in OTHER])
def test_oracle_opens_every_usable_object(model_id, tmp_path, physics_world):
    root = _single(tmp_path, model_id)
    obj = load_partnet_object(DEV / model_id)
    scenes = 20
    wins = 0
    for i in range(scenes):
        spec = physics_world.load(SceneKey(obj.category, "test", 0, i), assets=str(root))
        wins += physics_world.execute(oracle_pose(spec)).success
    assert wins >= 0.95 * scenes, f"{model_id}: the oracle opened {wins} of {scenes}"
