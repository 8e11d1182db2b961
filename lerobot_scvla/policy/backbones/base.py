"""The interface between the SC-VLA policy and a vision-language backbone.

A backbone owns its tokenizer, its image encoder and its language model. The policy only asks it for

* :meth:`VLMBackbone.answer_logits` — teacher-forced logits of answer tokens (training), and
* :meth:`VLMBackbone.start_session` — a model primed with images and a prompt, fed tokens by the decoders
  (:mod:`lerobot_scvla.policy.decoding`),

plus its parameter groups (for freezing and fine-tuning modes) and any files a checkpoint must carry
(:meth:`VLMBackbone.save_assets`). A backbone built on a pretrained base names the tensors it rebuilds from
that base (:meth:`VLMBackbone.base_state_keys`), which a checkpoint may leave out.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from pathlib import Path

import torch
from torch import nn

from lerobot_scvla.policy.decoding import DecodeSession, TextTokenizer

ImageList = Sequence[tuple[str, torch.Tensor]]
"""A prompt's images: ``(role, image)`` pairs; role ``front`` / ``end_state``; image ``(3, H, W)``, [0, 1]."""

PARAMETER_GROUPS = ("vision", "projector", "language_model", "adapters")


class VLMBackbone(nn.Module, ABC):
    """A vision-language model the policy prompts."""

    tokenizer: TextTokenizer
    default_finetune_mode: str = "full"
    """What ``--policy.adapters.finetune_mode=auto`` means for this backbone."""

    @abstractmethod
    def answer_logits(
        self,
        images: Sequence[ImageList],
        prompt_ids: Sequence[Sequence[int]],
        answer_ids: Sequence[Sequence[int]],
    ) -> torch.Tensor:
        """Teacher-forced logits: ``out[i, j]`` predicts ``answer_ids[i][j]``.

        Returns:
            ``(B, max answer length, vocab)`` logits (positions past an answer's end are padding).
        """

    @abstractmethod
    def start_session(self, images: ImageList, prompt_ids: Sequence[int]) -> DecodeSession:
        """Runs the prompt (images and text) and returns a session primed to decode the answer."""

    @abstractmethod
    def parameter_groups(self) -> dict[str, list[nn.Parameter]]:
        """Parameters by group: ``vision``, ``projector``, ``language_model``, ``adapters``."""

    def default_peft_targets(self) -> dict[str, object]:
        """Modules LeRobot's ``--peft`` wrapper targets by default (``target_modules`` etc.)."""
        return {}

    def base_state_keys(self, frozen_only: bool = False) -> set[str]:
        """State-dict keys (relative to the backbone) rebuilt from a pretrained base when the policy loads.

        Args:
            frozen_only: only those not trained now: a checkpoint leaves them out of ``model.safetensors``.
        """
        return set()

    def save_assets(self, directory: Path) -> None:  # noqa: B027  (optional hook)
        """Writes files a checkpoint needs besides ``model.safetensors`` (e.g. the tokenizer)."""
