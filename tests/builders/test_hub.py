"""The upload path with a fake Hub, and an unreachable Hub, without the network."""

import hashlib
import socket
import subprocess
from pathlib import Path

import pytest

from tests.conftest import venv_command

pytestmark = pytest.mark.render


class FakeApi:
    """Records what ``push_dataset`` asks of ``HfApi``."""

    endpoint = "https://hub.example"

    def __init__(self) -> None:
        self.calls: list[tuple[str, dict]] = []

    def __getattr__(self, name):
        def record(*args, **kwargs):
            self.calls.append((name, {"args": args, **kwargs}))

        return record


def closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def tree_digest(root: Path) -> str:
    h = hashlib.sha256()
    for p in sorted(root.rglob("*")):
        if p.is_file():
            h.update(str(p.relative_to(root)).encode())
            h.update(p.read_bytes())
    return h.hexdigest()


def test_push_uploads_the_folder_with_a_card_and_a_version_tag(tiny_dataset):
    from dataset_builders.hub import push_dataset

    api = FakeApi()
    url = push_dataset(tiny_dataset.root, "me/scvla_tiny", private=True, tags=["extra"], api=api)
    assert url == "https://hub.example/datasets/me/scvla_tiny"
    names = [name for name, _ in api.calls]
    assert names[0] == "create_repo" and "upload_folder" in names and names[-1] == "create_tag"
    calls = dict(api.calls)
    assert calls["create_repo"]["private"] is True and calls["create_repo"]["repo_type"] == "dataset"
    assert calls["upload_folder"]["folder_path"] == str(tiny_dataset.root)
    assert "images/" in calls["upload_folder"]["ignore_patterns"]
    assert calls["create_tag"]["tag"] == "v3.0"
    card = calls["upload_file"]["path_or_fileobj"].decode()
    assert calls["upload_file"]["path_in_repo"] == "README.md"
    for needle in ("- extra", "- scvla", "Feedback source", "Categories", "@misc{li_scvla", "meta/info.json"):
        assert needle in card


def test_unreachable_hub_raises_with_retry_advice_and_keeps_the_dataset(tiny_dataset):
    from huggingface_hub import HfApi

    from dataset_builders.hub import HubPushError, push_dataset

    before = tree_digest(tiny_dataset.root)
    api = HfApi(endpoint=f"http://127.0.0.1:{closed_port()}", token="hf_fake")
    with pytest.raises(HubPushError) as err:
        push_dataset(tiny_dataset.root, "me/scvla_tiny", api=api)
    msg = str(err.value)
    assert "The local dataset is complete and unchanged" in msg
    assert f"scvla-push-dataset --repo_id=me/scvla_tiny --root={tiny_dataset.root}" in msg
    assert err.value.root == tiny_dataset.root
    assert tree_digest(tiny_dataset.root) == before


@pytest.mark.slow
def test_cli_push_to_an_unreachable_hub_fails_cleanly(tiny_dataset):
    from lerobot_scvla.render.device import render_env

    before = tree_digest(tiny_dataset.root)
    env = render_env()
    env.update(HF_ENDPOINT=f"http://127.0.0.1:{closed_port()}", HF_HUB_OFFLINE="0", HF_TOKEN="hf_fake")
    cmd = [
        venv_command("scvla-build-dataset"),
        *tiny_dataset.cli_flags(),
        f"--root={tiny_dataset.root}",
        "--push_to_hub=true",
        "--progress=false",
    ]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 1, out.stderr[-3000:]
    assert "already holds this build" in out.stderr  # nothing was rebuilt
    assert "failed" in out.stderr and "scvla-push-dataset --repo_id=local/scvla_tiny" in out.stderr
    assert tree_digest(tiny_dataset.root) == before
