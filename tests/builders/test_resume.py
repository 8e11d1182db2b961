"""A build killed mid-way (SIGKILL) and rerun equals an uninterrupted one, frame by frame."""

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
import torch

from tests.conftest import venv_command

pytestmark = [pytest.mark.slow, pytest.mark.render]


def session_alive(pgid: int) -> bool:
    """Whether a non-zombie process of process group ``pgid`` is still running."""
    import psutil

    for proc in psutil.process_iter(["status"]):
        try:
            if os.getpgid(proc.pid) == pgid and proc.info["status"] != psutil.STATUS_ZOMBIE:
                return True
        except (ProcessLookupError, psutil.Error):
            continue
    return False


def assert_same_dataset(a: Path, b: Path, repo_id: str) -> None:
    """Same files, same metadata (parsed), same tables, same decoded frames (write timestamps aside)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    files_a = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    files_b = sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
    assert files_a == files_b
    for rel in files_a:
        if rel.suffix == ".json":
            assert json.loads((a / rel).read_text()) == json.loads((b / rel).read_text()), rel
        elif rel.suffix == ".parquet":
            assert pq.read_table(a / rel).equals(pq.read_table(b / rel)), rel
        else:
            assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel
    da = LeRobotDataset(repo_id, root=a, depth_output_unit="m")
    db = LeRobotDataset(repo_id, root=b, depth_output_unit="m")
    assert len(da) == len(db)
    for i in range(len(da)):
        x, y = da[i], db[i]
        assert x.keys() == y.keys()
        for key in x:
            if isinstance(x[key], torch.Tensor):
                assert torch.equal(x[key], y[key]), (i, key)
            else:
                assert x[key] == y[key], (i, key)


def test_killed_build_reruns_only_unfinished_shards_and_matches(tiny_dataset, tmp_path):
    from lerobot_scvla.render.device import render_env

    root = tmp_path / "killed"
    manifest = root.with_name(root.name + ".build") / "manifest.json"
    cmd = [
        venv_command("scvla-build-dataset"),
        *tiny_dataset.cli_flags(),
        f"--root={root}",
        "--num_workers=2",  # the reference was built in-process: worker count must not matter
        "--progress=false",
    ]
    env = render_env()
    log = open(tmp_path / "first.log", "w")  # noqa: SIM115 - closed below
    proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    done_at_kill = 0
    deadline = time.monotonic() + 480
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if manifest.is_file():
                done_at_kill = len(json.loads(manifest.read_text())["shards"])
                if done_at_kill >= 1:
                    os.kill(proc.pid, signal.SIGKILL)  # the main process only, as a crash would
                    break
            time.sleep(0.05)
        proc.wait(timeout=30)
    finally:
        log.close()
    assert proc.returncode == -signal.SIGKILL, (tmp_path / "first.log").read_text()[-3000:]
    assert 1 <= done_at_kill < 6 and not root.exists()
    finished = json.loads(manifest.read_text())["shards"]
    stamps = {
        r["shard"]: (manifest.parent / "shards" / f"shard-{r['shard']:05d}" / "scvla_shard.json")
        .stat()
        .st_mtime_ns
        for r in finished
    }
    t0 = time.monotonic()
    while session_alive(proc.pid) and time.monotonic() - t0 < 60:  # orphaned workers stop by themselves
        time.sleep(0.2)
    assert not session_alive(proc.pid), "workers outlived the killed build"

    rerun = subprocess.run([*cmd, "--keep_shards=true"], env=env, capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr[-3000:]
    assert "Resuming" in rerun.stderr
    assert len(json.loads(manifest.read_text())["shards"]) == 6
    for shard, stamp in stamps.items():  # finished shards were kept, not rebuilt
        info = manifest.parent / "shards" / f"shard-{shard:05d}" / "scvla_shard.json"
        assert info.stat().st_mtime_ns == stamp
    assert_same_dataset(root, tiny_dataset.root, tiny_dataset.repo_id)
