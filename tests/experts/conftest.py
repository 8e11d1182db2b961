"""Shared fixtures of the expert tests: synthetic RGB-D views, a tiny trained position expert, a stand-in
OpenAI-compatible chat server on loopback (none of these needs the simulator or the network), and the
builders' tiny dataset (rendered once per session, for the tests marked ``render``)."""

from __future__ import annotations

import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import numpy as np
import pytest

from tests.builders.conftest import tiny_dataset  # noqa: F401  (the builders' session fixture)

SECRET_KEY = "sk-test-Zq8vN3-never-write-me"
KEY_ENV = "SCVLA_TEST_REASONING_KEY"


def plane_view(
    normal,
    distance: float = 5.0,
    size: int = 32,
    region: tuple[int, int, int, int] | None = None,
    task: str = "open the drawer",
    fovy_deg: float = 35.0,
    noise: float = 0.0,
    seed: int = 0,
):
    """A camera (OpenCV frame) facing a plane ``n . x = -distance`` (``n`` the outward normal, towards the
    camera); the rectangle ``region = (u0, u1, v0, v1)`` is painted red. Returns ``(view, region mask)``."""
    from lerobot_scvla.experts.views import RGBDView

    n = np.asarray(normal, dtype=np.float64)
    n /= np.linalg.norm(n)
    f = size / 2 / np.tan(np.radians(fovy_deg) / 2)
    k = np.array([[f, 0, size / 2], [0, f, size / 2], [0, 0, 1.0]])
    v, u = np.mgrid[0:size, 0:size].astype(np.float64) + 0.5
    rays = np.stack([(u - size / 2) / f, (v - size / 2) / f, np.ones_like(u)], axis=-1)
    t = -distance / (rays @ n)
    depth = np.where(t > 0, t, 0.0)
    if noise:
        depth = depth + np.random.default_rng(seed).normal(0.0, noise, depth.shape) * (depth > 0)
    rgb = np.full((size, size, 3), 120, dtype=np.uint8)
    mask = np.zeros((size, size), dtype=bool)
    if region is not None:
        u0, u1, v0, v1 = region
        mask[v0:v1, u0:u1] = True
        rgb[mask] = (220, 40, 40)
    return RGBDView.create(
        rgb, depth.astype(np.float32), k, np.hstack([np.eye(3), np.zeros((3, 1))]), task
    ), mask


def synthetic_samples(count: int = 24, size: int = 32, seed: int = 0):
    """Position samples whose affordance region is a red rectangle at a random place on a tilted plane."""
    from lerobot_scvla.experts.position_data import PositionSample

    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        normal = np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), -1.0])
        w, h = rng.integers(5, 10, size=2)
        u0, v0 = rng.integers(2, size - 12, size=2)
        view, mask = plane_view(normal, 5.0, size, (u0, u0 + w, v0, v0 + h), seed=i)
        pos = (u0 + w // 2, v0 + h // 2)
        neg = ((u0 + w + 3) % size, (v0 + h + 3) % size)
        contacts = np.array([pos, neg], dtype=np.int64)
        labels = np.array([1.0, float(mask[neg[1], neg[0]])], dtype=np.float32)
        out.append(PositionSample(view, contacts, labels, mask, ("Synthetic", "train", i)))
    return out


@pytest.fixture(scope="session")
def samples():
    return synthetic_samples()


@pytest.fixture(scope="session")
def position_checkpoint(samples, tmp_path_factory) -> Path:
    """A tiny position expert trained briefly on the synthetic samples (its quality does not matter)."""
    from lerobot_scvla.experts.configuration_position import PositionExpertConfig
    from lerobot_scvla.experts.train_position import TrainPositionExpertConfig, train_position_expert

    out = tmp_path_factory.mktemp("position_expert") / "ckpt"
    cfg = TrainPositionExpertConfig(
        model=PositionExpertConfig(input_size=32, widths=[8, 8, 16, 16]),
        output_dir=str(out),
        steps=30,
        batch_size=8,
        val_fraction=0.2,
        eval_every=30,
        log_every=10,
    )
    train_position_expert(cfg, samples=samples)
    return out


class _ChatHandler(BaseHTTPRequestHandler):
    server: _ChatServer

    def log_message(self, format, *args):  # silence the default stderr logging
        pass

    def do_POST(self):
        srv = self.server
        body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
        srv.requests.append({"path": self.path, "auth": self.headers.get("Authorization"), "body": body})
        mode = srv.mode
        if mode == "slow":
            time.sleep(srv.delay)
        if mode == "error":
            self.send_response(500)
            self.end_headers()
            return
        answer = srv.answer if mode != "garbage" else "I am not able to say which point; the image is blurry."
        payload = {"choices": [{"message": {"role": "assistant", "content": answer}}]}
        data = json.dumps(payload).encode()
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(data)))
        self.end_headers()
        self.wfile.write(data)


class _ChatServer(ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self):
        super().__init__(("127.0.0.1", 0), _ChatHandler)
        self.requests: list[dict] = []
        self.mode = "answer"
        self.answer = "2"
        self.delay = 2.0

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self.server_address[1]}/v1"

    def set(self, mode: str = "answer", answer: str = "2") -> None:
        self.mode, self.answer = mode, answer
        self.requests.clear()


@pytest.fixture(scope="session")
def chat_server():
    """A stand-in OpenAI-compatible ``/v1/chat/completions`` server on loopback (modes: answer, garbage, slow,
    error)."""
    server = _ChatServer()
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield server
    server.shutdown()
    server.server_close()


@pytest.fixture
def stand_in(chat_server):
    chat_server.set()
    return chat_server


@pytest.fixture
def closed_port_url() -> str:
    """A loopback URL where nothing listens (the server is down)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    return f"http://127.0.0.1:{port}/v1"
