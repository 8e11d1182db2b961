"""CPL's ``--method=ewc``: the Fisher of the round-0 model on the original training data, written once.

The fine-tunes then add ``λ Σ F (θ − θ*)²`` (:mod:`lerobot_scvla.policy.ewc`) with the file this writes. The
estimate uses what the fine-tunes train: the fast prompt only, the LoRA adapters only
(``finetune_mode=adapters``), on batches of the original training dataset drawn with a seed.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

EWC_FILE = "ewc_state.safetensors"


def write_ewc_state(
    checkpoint: str | Path,
    dataset_root: str | Path,
    path: str | Path,
    batches: int,
    batch_size: int,
    seed: int = 0,
) -> dict[str, Any]:
    """Estimates the Fisher of ``checkpoint`` on ``dataset_root`` and writes it to ``path`` atomically.

    Returns:
        The estimate's figures (:func:`lerobot_scvla.policy.ewc.estimate_fisher`).
    """
    import torch
    from lerobot.policies.factory import make_pre_post_processors

    from lerobot_scvla.policy.ewc import estimate_fisher
    from lerobot_scvla.policy.modeling_scvla import SCVLAPolicy
    from lerobot_scvla.video_decoding import open_dataset

    policy = SCVLAPolicy.from_pretrained(checkpoint)
    cfg = policy.config
    if cfg.adapters.finetune_mode != "adapters":
        raise ValueError(
            f"{checkpoint} trains with finetune_mode={cfg.adapters.finetune_mode!r}: EWC's Fisher must be "
            "taken over the adapters the fine-tunes train (CPL's round-0 checkpoint)."
        )
    cfg.cofinetune.fast_weight, cfg.cofinetune.detect_weight = 1.0, 0.0
    cfg.cofinetune.cause_weight, cfg.cofinetune.correct_weight = 0.0, 0.0
    pre, _ = make_pre_post_processors(cfg, pretrained_path=str(checkpoint))
    data = open_dataset("local/ewc_original", root=dataset_root, depth_output_unit="m")
    loader = torch.utils.data.DataLoader(
        data, batch_size=batch_size, shuffle=True, generator=torch.Generator().manual_seed(seed)
    )

    def stream() -> Any:
        for i, batch in enumerate(loader):
            if i >= batches:
                return
            yield pre(batch)

    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    figures = estimate_fisher(policy, stream(), tmp)
    os.replace(tmp, path)
    return figures
