"""``CPLConfig``: the flags of ``scvla-cpl`` (draccus, LeRobot's style: ``--policy.path=<checkpoint>``)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from lerobot_scvla.scenes import PROCEDURAL

METHODS = ("ema", "finetune", "replay", "lwf", "ewc")
"""``ema``: the paper's CPL (adapters + EMA of the weights, α = 0.999 per optimizer step); ``finetune``: the
same fine-tune without the EMA (Appendix D's plain fine-tuning); ``replay``: without the EMA, with a fraction
of the original training data mixed into every fine-tune (experience replay); ``lwf``: without the EMA, with
learning-without-forgetting distillation towards the round-0 model's answers on the new samples; ``ewc``:
without the EMA, with elastic weight consolidation (the Fisher of the round-0 model on the original training
data, ``--replay_dataset``, weighting a pull towards its weights)."""

EMA_GRANULARITIES = ("step", "update")
"""Where ``method=ema`` averages: after every optimizer step (the default; a shadow of the adapters rides
along in the checkpoint and is what runs) or once per fine-tune (the weights after a fine-tune are blended
with the weights before it, and the blend is the next round's model)."""

TRAIN_ON = ("all", "new")
DEFAULT_REPLAY_FRACTION = 0.5
"""The replay fraction ``--method=replay`` uses when ``--replay_fraction`` is left at 0."""


@dataclass
class CPLPolicyConfig:
    """The checkpoint CPL starts from.

    Attributes:
        path: the base checkpoint (a ``pretrained_model`` folder written by ``lerobot-train``).
        device: ``cpu`` or ``cuda`` (rollouts and fine-tunes).
    """

    path: str = ""
    device: str = "cpu"


@dataclass
class CPLScenesConfig:
    """The scenes CPL rolls out on, and the scenes it evaluates.

    Attributes:
        task: the CPL scenes' categories: ``all`` (the training categories, ``seen``, and the ``unseen``
            ones), ``seen``, ``unseen`` or categories, comma-separated. Success is reported for seen and
            unseen categories apart.
        per_category: CPL scenes (test split) per category: scene indices ``first_index`` ...
            ``first_index + per_category - 1``; every round rolls out on the same scenes (the paper's Test).
        first_index: the first scene index (``lerobot-eval --seed``).
        test_b: also evaluate the fast system on Test B (the same scenes with a new object yaw and camera).
        train_per_category: evaluate the fast system on this many training-split scenes per category of
            ``train_task`` after every round (forgetting); 0 = off.
        train_task: the categories of that check (the training categories).
        seed: the scene salt (``--env.seed``; the training data's).
        assets: ``procedural`` or a folder of PartNet-Mobility objects.
        image_size: the env's image size; 0 = the checkpoint's ``image_size``.
    """

    task: str = "all"
    per_category: int = 5
    first_index: int = 0
    test_b: bool = True
    train_per_category: int = 0
    train_task: str = "seen"
    seed: int = 0
    assets: str = PROCEDURAL
    image_size: int = 0


@dataclass
class CPLConfig:
    """Continuous policy learning: the fast system learns from the slow system's successful corrections.

    Attributes:
        policy: the base checkpoint (``--policy.path``) and the device.
        output_dir: the run's folder (the buffer, every round's checkpoint and results; a rerun with the same
            flags resumes there).
        rounds: CPL rounds (each: fast + slow rollouts, samples, a fine-tune once enough are new, evaluation).
        samples_per_update: K, the new corrected samples that trigger a fine-tune (50, as in the paper); fewer
            carry over to the next round.
        steps_per_update: optimizer steps of one fine-tune (100: at α = 0.999 per step the EMA moves about
            10 % of the way to the fine-tuned weights per update).
        batch_size: frames per optimizer step.
        lr: peak learning rate of a fine-tune (cosine decay over ``steps_per_update``).
        warmup_steps: its linear warm-up.
        method: ``ema`` (the paper), ``finetune`` (no EMA) or ``replay`` (no EMA, plus replay of the original
            training data); :data:`METHODS`.
        ema_decay: α of ``method=ema`` per optimizer step (``--policy.adapters.ema_decay``).
        ema_granularity: ``step`` (the default: the EMA after every optimizer step) or ``update`` (one blend
            per fine-tune: ``weights = α_u · before + (1 − α_u) · after``); :data:`EMA_GRANULARITIES`.
        lwf_weight: the distillation weight of ``method=lwf`` (``--policy.cofinetune.lwf_weight``).
        ewc_weight: λ of ``method=ewc`` (``--policy.cofinetune.ewc_weight``; not tuned).
        ewc_batches: batches of the original data (``--replay_dataset``) the Fisher is estimated on.
        ema_update_decay: α_u of ``ema_granularity=update``; 0 = ``ema_decay ** steps_per_update`` (0.905 at
            the defaults), which moves the weights as far per fine-tune as the per-step EMA moves its shadow
            towards weights that stay put, so the two granularities compare at one effective rate.
        train_on: ``all`` (every sample in the buffer so far) or ``new`` (only the samples since the last
            fine-tune).
        replay_fraction: fraction of every fine-tune's frames drawn from the original training data
            (``replay_dataset``); 0 = none (the paper's setting); ``method=replay`` uses 0.5 when this is 0.
        replay_dataset: the original training LeRobotDataset's folder (for replay).
        max_corrections: slow-system corrections per episode in the rollouts (the env allows one more
            attempt).
        expert: the slow system's experts in the rollouts (``--policy.experts.name``); empty = the
            checkpoint's own setting (``learned`` with its ``experts.path`` when it was trained so).
        expert_path: the learned experts' folder (``--policy.experts.path``); empty = the checkpoint's.
        correct_with: ``model`` or ``candidate`` (``--policy.ablations.correct_with``); empty = the
            checkpoint's.
        rollout_policy_args: more ``--policy.*`` flags for the fast + slow rollouts.
        results_file: also write the rounds' results to this JSON file (e.g. ``docs/results/cpl_demo.json``).
        plot: also draw fast success per round (Test, Test B, training scenes) into this PNG.
        overwrite: discard an unfinished run in ``output_dir`` made with other flags (else an error).
        timeout_s: seconds before one ``lerobot-eval`` / ``lerobot-train`` subprocess is killed (0 = none).
    """

    policy: CPLPolicyConfig = field(default_factory=CPLPolicyConfig)
    output_dir: str = ""
    rounds: int = 4
    samples_per_update: int = 50
    steps_per_update: int = 100
    batch_size: int = 8
    lr: float = 1e-4
    warmup_steps: int = 10
    method: str = "ema"
    ema_decay: float = 0.999
    ema_granularity: str = "step"
    ema_update_decay: float = 0.0
    lwf_weight: float = 1.0
    ewc_weight: float = 1000.0
    ewc_batches: int = 20
    train_on: str = "all"
    replay_fraction: float = 0.0
    replay_dataset: str = ""
    scenes: CPLScenesConfig = field(default_factory=CPLScenesConfig)
    max_corrections: int = 3
    expert: str = ""
    expert_path: str = ""
    correct_with: str = ""
    rollout_policy_args: list[str] = field(default_factory=list)
    results_file: str = ""
    plot: str = ""
    overwrite: bool = False
    timeout_s: float = 0.0

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"--method={self.method!r} is not one of {', '.join(METHODS)}.")
        if self.train_on not in TRAIN_ON:
            raise ValueError(f"--train_on={self.train_on!r} is not one of {', '.join(TRAIN_ON)}.")
        if self.rounds < 1 or self.samples_per_update < 1 or self.steps_per_update < 1:
            raise ValueError("--rounds, --samples_per_update and --steps_per_update must be >= 1.")
        if not 0.0 < self.ema_decay < 1.0:
            raise ValueError(f"--ema_decay must be in (0, 1), got {self.ema_decay}.")
        if self.ema_granularity not in EMA_GRANULARITIES:
            raise ValueError(
                f"--ema_granularity={self.ema_granularity!r} is not one of {', '.join(EMA_GRANULARITIES)}."
            )
        if not 0.0 <= self.ema_update_decay < 1.0:
            raise ValueError(f"--ema_update_decay must be in [0, 1), got {self.ema_update_decay}.")
        if not 0.0 <= self.replay_fraction < 1.0:
            raise ValueError(f"--replay_fraction must be in [0, 1), got {self.replay_fraction}.")
        if self.max_corrections < 1:
            raise ValueError("--max_corrections must be >= 1: CPL learns from the slow system's corrections.")
        if self.scenes.per_category < 1:
            raise ValueError("--scenes.per_category must be >= 1.")

    def validate_paths(self) -> None:
        """Raises ``ValueError`` unless the paths a run needs are set."""
        if not self.policy.path:
            raise ValueError("--policy.path=<checkpoint> is required (a pretrained_model folder).")
        if not self.output_dir:
            raise ValueError("--output_dir=<folder> is required.")
        if self.method == "ewc" and not self.replay_dataset:
            raise ValueError("--method=ewc needs --replay_dataset=<the original training dataset's folder>.")
        if self.effective_replay_fraction > 0 and not self.replay_dataset:
            raise ValueError("Replay needs --replay_dataset=<the original training dataset's folder>.")

    @property
    def use_ema(self) -> bool:
        """Whether the fine-tunes keep a per-step EMA of the weights (``method=ema``, ``step``)."""
        return self.method == "ema" and self.ema_granularity == "step"

    @property
    def update_blend(self) -> float | None:
        """α_u of a per-update EMA (``method=ema``, ``update`` granularity), else None."""
        if self.method != "ema" or self.ema_granularity != "update":
            return None
        return self.ema_update_decay or self.ema_decay**self.steps_per_update

    @property
    def effective_replay_fraction(self) -> float:
        """The replay fraction in use (``method=replay`` defaults to :data:`DEFAULT_REPLAY_FRACTION`)."""
        if self.method == "replay" and self.replay_fraction == 0.0:
            return DEFAULT_REPLAY_FRACTION
        return self.replay_fraction

    def run_params(self) -> dict[str, Any]:
        """The flags a resumed run must share with the run it resumes.

        All but the round count, the timeout, the results file, the plot and ``overwrite``.
        """
        data = asdict(self)
        for key in ("rounds", "results_file", "plot", "overwrite", "timeout_s"):
            data.pop(key)
        return data
