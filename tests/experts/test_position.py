"""The position expert: save / load, training, top-k picking, hit rates, input features."""

import json

import numpy as np
import pytest
import torch

from tests.experts.conftest import plane_view


def test_save_load_round_trip(tmp_path):
    from lerobot_scvla.experts.configuration_position import PositionExpertConfig
    from lerobot_scvla.experts.position import PositionExpert

    torch.manual_seed(0)
    cfg = PositionExpertConfig(input_size=32, widths=[8, 8, 16, 16], task_vocab=["drawer", "open"])
    expert = PositionExpert(cfg)
    expert.save_pretrained(tmp_path / "ckpt")
    assert sorted(p.name for p in (tmp_path / "ckpt").iterdir()) == ["config.json", "model.safetensors"]
    loaded = PositionExpert.from_pretrained(tmp_path / "ckpt")
    assert loaded.config == cfg
    for (ka, a), (kb, b) in zip(
        expert.net.state_dict().items(), loaded.net.state_dict().items(), strict=True
    ):
        assert ka == kb and torch.equal(a, b)
    view, _ = plane_view([0.1, -0.2, -1.0], region=(4, 12, 4, 12))
    np.testing.assert_array_equal(expert.heatmap(view), loaded.heatmap(view))


def test_from_pretrained_explains_a_missing_checkpoint(tmp_path):
    from lerobot_scvla.experts.position import PositionExpert

    with pytest.raises(FileNotFoundError, match="scvla-train-position-expert"):
        PositionExpert.from_pretrained(tmp_path)


def test_config_rejects_bad_values():
    from lerobot_scvla.experts.configuration_position import PositionExpertConfig

    with pytest.raises(ValueError, match="multiple of 8"):
        PositionExpertConfig(input_size=30)
    with pytest.raises(ValueError, match="Not a position expert"):
        PositionExpertConfig(type="scvla")


def test_training_a_few_steps_reduces_the_loss(samples, tmp_path):
    from lerobot_scvla.experts.configuration_position import PositionExpertConfig
    from lerobot_scvla.experts.train_position import TrainPositionExpertConfig, train_position_expert

    cfg = TrainPositionExpertConfig(
        model=PositionExpertConfig(input_size=32, widths=[8, 8, 16, 16]),
        output_dir=str(tmp_path / "run"),
        steps=25,
        batch_size=8,
        val_fraction=0.25,
        eval_every=25,
        log_every=5,
    )
    result = train_position_expert(cfg, samples=samples)
    assert result.last_loss < 0.8 * result.first_loss
    assert {"val_loss", "val_top1", "val_top5"} <= set(result.val)
    lines = [json.loads(line) for line in (tmp_path / "run" / "train_log.jsonl").read_text().splitlines()]
    assert lines[0]["step"] == 1 and lines[-1]["step"] == 25
    assert cfg.model.task_vocab == ["drawer", "open"]  # filled from the data's tasks
    with pytest.raises(FileExistsError, match="overwrite"):
        train_position_expert(cfg, samples=samples)


def test_top_k_pixels_keeps_points_apart():
    from lerobot_scvla.experts.position import top_k_pixels

    heat = np.zeros((10, 10))
    heat[2, 3], heat[2, 4], heat[7, 7], heat[5, 0] = 0.9, 0.8, 0.7, 0.1
    valid = np.ones((10, 10), dtype=bool)
    picks = top_k_pixels(heat, valid, 3, radius=2.0)
    assert picks.tolist() == [[3, 2], [7, 7], [0, 5]]  # (u, v); (4, 2) is suppressed by (3, 2)
    valid[7, 7] = False
    assert top_k_pixels(heat, valid, 2, radius=2.0).tolist() == [[3, 2], [0, 5]]
    assert top_k_pixels(heat, valid, 3, radius=2.0, min_score=0.5).tolist() == [[3, 2]]


def test_hit_rates_on_a_hand_made_case():
    from lerobot_scvla.experts.metrics import hit_rates

    mask = np.zeros((8, 8), dtype=bool)
    mask[2:4, 5:7] = True  # rows 2-3, columns 5-6
    picks = [
        np.array([[5, 2], [0, 0]]),  # top-1 hit
        np.array([[0, 0], [1, 1], [6, 3]]),  # hit at rank 3
        np.array([[0, 0]] * 5 + [[5, 3]]),  # hit only at rank 6
        np.zeros((0, 2)),  # no picks: a miss
    ]
    rates = hit_rates(picks, [mask] * 4, ks=(1, 3, 5, 6))
    assert rates == {1: 0.25, 3: 0.5, 5: 0.5, 6: 0.75}
    with pytest.raises(ValueError):
        hit_rates(picks, [mask])


def test_predict_returns_pixels_points_and_heatmap(position_checkpoint):
    from lerobot_scvla.experts.position import PositionExpert

    expert = PositionExpert.from_pretrained(position_checkpoint)
    view, _ = plane_view([0.2, 0.1, -1.0], region=(10, 18, 6, 12))
    out = expert.predict(view, 5)
    assert len(out) == 5 and out.heatmap.shape == (32, 32)
    assert np.all(np.diff(out.scores) <= 1e-9)  # best first
    np.testing.assert_allclose(out.points, view.points[out.pixels[:, 1], out.pixels[:, 0]])
    d = np.linalg.norm(out.pixels[:, None] - out.pixels[None], axis=-1) + np.eye(5) * 99
    assert d.min() >= expert.config.nms_radius * 32


def test_input_features_and_flip():
    from lerobot_scvla.experts.features import INPUT_CHANNELS, flip_horizontal, network_input, task_vector

    view, _ = plane_view([0.3, 0.0, -1.0], region=(2, 8, 2, 8))
    x = network_input(view, 32)
    assert x.shape == (len(INPUT_CHANNELS), 32, 32)
    nx = INPUT_CHANNELS.index("nx")
    assert float(x[nx].mean()) > 0.2  # the normal leans to +x (towards the camera's right)
    y = flip_horizontal(x)
    assert float(y[nx].mean()) < -0.2
    torch.testing.assert_close(flip_horizontal(y), x)
    assert task_vector("open the drawer", ["door", "drawer", "open"]).tolist() == [0.0, 1.0, 1.0]
