"""Configuration of the position expert's network, saved as ``config.json`` beside ``model.safetensors``.

Saved and loaded the way LeRobot's :class:`~lerobot.configs.PreTrainedConfig` is (``draccus.dump`` /
``draccus.parse`` of a JSON file), so a checkpoint folder reads like a LeRobot pretrained module.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import draccus

from lerobot_scvla.experts.features import INPUT_CHANNELS

CONFIG_NAME = "config.json"
WEIGHTS_NAME = "model.safetensors"
EXPERT_TYPE = "scvla_position_expert"


@dataclass
class PositionExpertConfig:
    """The per-pixel actionability network (Where2Act's role) and how its contact points are picked.

    Attributes:
        type: the checkpoint kind (checked on load).
        input_size: square size the RGB-D channels are resized to (the heat map is resized back).
        widths: channels of the U-Net's four levels (each level halves the resolution).
        task_vocab: words of the training tasks; the task's words in it condition the network (FiLM).
        nms_radius: contact points are at least this far apart, as a fraction of the image width.
        min_score: contact points scoring below this are dropped (but at least one is always returned).
    """

    type: str = EXPERT_TYPE
    input_size: int = 64
    widths: list[int] = field(default_factory=lambda: [16, 32, 48, 64])
    task_vocab: list[str] = field(default_factory=list)
    nms_radius: float = 0.05
    min_score: float = 0.0

    def __post_init__(self) -> None:
        if self.type != EXPERT_TYPE:
            raise ValueError(f"Not a position expert config: type={self.type!r} (expected {EXPERT_TYPE!r}).")
        if self.input_size < 32 or self.input_size % 8:
            raise ValueError(f"input_size must be a multiple of 8 and >= 32, got {self.input_size}.")
        if len(self.widths) != 4 or any(w < 4 for w in self.widths):
            raise ValueError(f"widths must be 4 channel counts >= 4, got {self.widths}.")
        if not 0.0 <= self.nms_radius < 0.5:
            raise ValueError(f"nms_radius must be in [0, 0.5), got {self.nms_radius}.")

    @property
    def in_channels(self) -> int:
        """Input channels (:data:`lerobot_scvla.experts.features.INPUT_CHANNELS`)."""
        return len(INPUT_CHANNELS)

    def save_pretrained(self, directory: str | Path) -> Path:
        """Writes ``config.json`` into ``directory`` (created) and returns its path."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        path = directory / CONFIG_NAME
        with open(path, "w") as f, draccus.config_type("json"):
            draccus.dump(self, f, indent=4)
        return path

    @classmethod
    def from_pretrained(cls, directory: str | Path) -> PositionExpertConfig:
        """Reads ``directory/config.json``.

        Raises:
            FileNotFoundError: naming the missing file and how to make one.
        """
        path = Path(directory) / CONFIG_NAME
        if not path.is_file():
            raise FileNotFoundError(
                f"No position expert at {directory}: {CONFIG_NAME} is missing. Train one with "
                "scvla-train-position-expert --output_dir=<dir>."
            )
        with draccus.config_type("json"):
            return draccus.parse(cls, str(path), args=[])
