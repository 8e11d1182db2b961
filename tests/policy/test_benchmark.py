import json
import subprocess
import sys

import pytest

from lerobot_scvla.policy.train import offline_env
from tests.conftest import REPO


@pytest.mark.slow
def test_benchmark_example_runs(tmp_path):
    out = tmp_path / "bench.json"
    cmd = [
        sys.executable, str(REPO / "examples" / "benchmark_policy.py"), "--image_size=64", "--steps=6",
        "--act_steps=6", "--batch_size=4", "--decode_samples=2", "--max_new_tokens=16",
        f"--work_dir={tmp_path}", f"--output_json={out}",
    ]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, env=offline_env(), cwd=REPO, timeout=900)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-4000:]
    results = json.loads(out.read_text())
    assert [r["policy"] for r in results["train"]] == ["scvla", "act"]
    assert all(r["samples_per_s"] > 0 and r["peak_rss_mb"] > 0 for r in results["train"])
    constrained, free = results["decode"]["constrained"], results["decode"]["free"]
    assert constrained["parsed"] == 1.0 and constrained["generated_tokens"] == 9
    assert free["generated_tokens"] <= 16
    assert "ms/pose" in proc.stdout
