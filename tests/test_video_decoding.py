"""Video streams through LeRobot's own writer and loader, with the decoder SC-VLA selects."""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest

from lerobot_scvla import video_decoding
from lerobot_scvla.video_decoding import open_dataset, video_backend

FRAMES = 6
SIZE = 32


def _frame(i: int) -> np.ndarray:
    """A frame with a left-right gradient whose level steps with ``i`` (lossy codecs keep it within a few)."""
    ramp = np.linspace(0, 120, SIZE, dtype=np.float32)[None, :, None]
    return np.broadcast_to(ramp + 20 * i, (SIZE, SIZE, 3)).astype(np.uint8).copy()


def _write(root, repo_id: str, vcodec: str):
    from lerobot.configs.video import RGBEncoderConfig
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    features = {
        "observation.images.front": {"dtype": "video", "shape": (SIZE, SIZE, 3), "names": ["h", "w", "c"]},
        "action": {"dtype": "float32", "shape": (2,), "names": ["a", "b"]},
    }
    ds = LeRobotDataset.create(
        repo_id, fps=10, features=features, root=root, use_videos=True, video_backend=video_backend(),
        rgb_encoder=RGBEncoderConfig(vcodec=vcodec, g=2),
    )  # fmt: skip
    for i in range(FRAMES):
        ds.add_frame({"observation.images.front": _frame(i), "action": np.float32([i, -i]), "task": "t"})
    ds.save_episode()
    ds.finalize()


@pytest.mark.slow
def test_av1_and_h264_streams_decode_through_lerobots_loader(tmp_path, caplog):
    written = {"AV1": ("libsvtav1", "av1"), "H.264": ("h264", "h264")}
    for name, (vcodec, stream_codec) in written.items():
        root = tmp_path / vcodec
        _write(root, f"local/video_{vcodec}", vcodec)
        info = json.loads((root / "meta" / "info.json").read_text())
        assert info["features"]["observation.images.front"]["info"]["video.codec"] == stream_codec, name
        with caplog.at_level(logging.WARNING):
            ds = open_dataset(f"local/video_{vcodec}", root=root)
        assert "torchcodec" not in caplog.text, "the decoder is chosen without LeRobot's fallback warning"
        assert len(ds) == FRAMES
        for i in (0, 3, FRAMES - 1):
            item = ds[i]
            img = item["observation.images.front"]  # CHW float in [0, 1]
            assert tuple(img.shape) == (3, SIZE, SIZE), name
            decoded = (img.permute(1, 2, 0).numpy() * 255.0).astype(np.float32)
            err = np.abs(decoded - _frame(i).astype(np.float32)).mean()
            assert err < 6.0, f"{name} frame {i}: mean error {err:.1f} of 255"
            np.testing.assert_allclose(item["action"].numpy(), [i, -i])


def test_backend_is_explicit_and_overridable(monkeypatch):
    assert video_backend() in video_decoding.BACKENDS
    video_decoding.video_backend.cache_clear()
    monkeypatch.setenv(video_decoding.ENV_VAR, "pyav")
    try:
        assert video_backend() == "pyav"
        video_decoding.video_backend.cache_clear()
        monkeypatch.setenv(video_decoding.ENV_VAR, "ffmpeg")
        with pytest.raises(ValueError, match="SCVLA_VIDEO_BACKEND='ffmpeg' is not a video backend"):
            video_backend()
        if video_decoding.torchcodec_error() is not None:
            video_decoding.video_backend.cache_clear()
            monkeypatch.setenv(video_decoding.ENV_VAR, "torchcodec")
            with pytest.raises(ValueError, match="torchcodec cannot load FFmpeg's shared libraries.*fix:"):
                video_backend()
    finally:
        video_decoding.video_backend.cache_clear()


def test_decoder_report_checks_each_codec():
    backend, _, checks = video_decoding.decoder_report()
    assert backend == video_backend()
    assert [c.codec for c in checks] == ["AV1", "H.264", "HEVC"]
    assert all(c.ok for c in checks), checks
