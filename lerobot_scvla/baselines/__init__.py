"""Baseline policies that ``lerobot-train`` / ``lerobot-eval`` run beside SC-VLA.

* ``scvla_constant``: one learned pose for every scene (the constant-pose baseline).
* ``scvla_replay``: replays poses from a file per (scene, attempt); scenes of known outcome for scoring tests,
  and any externally computed poses (an oracle, an ablation) through ``lerobot-eval``.
* ``scvla_experts``: the learned experts' own zero-shot pose (position -> reasoning -> rotation), the paper's
  "Experts" row (:mod:`lerobot_scvla.experts`).
"""
