"""Fixtures for tests and benchmarks: small data and models built here, nothing downloaded.

* :func:`build_synthetic_dataset`: a tiny LeRobotDataset with SC-VLA's real schema (random scenes, poses and
  labels), for policy tests and benchmarks that need no SAPIEN.
* :func:`make_scene`, :func:`failed_pose`: synthetic scenes and failed poses for the slow system.
* :func:`build_tiny_hf_model`: a tiny Hugging Face image-text-to-text model (Idefics3 / SmolVLM, Qwen2-VL or
  PaliGemma architecture, random weights, a tokenizer trained on SC-VLA's prompts) written with
  ``save_pretrained``, so the real loading code is exercised offline (``python -m
  lerobot_scvla.testing.hf_tiny ARCH DIR``).
* :func:`write_recording`, :func:`so101_pick_joints`: ``lerobot-record``-like datasets (an SO-101's joints in
  LeRobot's units, an optional camera) for the keyframe builder.
* :func:`record_so101_episodes`: a simulated SO-101 teleoperation recording (SAPIEN, AV1 camera, drawer).
* :class:`SimSO101Robot` (``--robot.type=scvla_sim_so101``): a simulated LeRobot ``Robot``.

Heavy imports happen when a function is used, not on import.
"""

from __future__ import annotations

from typing import Any

_EXPORTS = {
    "build_synthetic_dataset": "lerobot_scvla.testing.synthetic_data",
    "make_scene": "lerobot_scvla.testing.synthetic_data",
    "failed_pose": "lerobot_scvla.testing.synthetic_data",
    "build_tiny_hf_model": "lerobot_scvla.testing.hf_tiny",
    "TINY_ARCHITECTURES": "lerobot_scvla.testing.hf_tiny",
    "write_recording": "lerobot_scvla.testing.recordings",
    "so101_pick_joints": "lerobot_scvla.testing.recordings",
    "record_so101_episodes": "lerobot_scvla.testing.so101_recording",
    "SimSO101Robot": "lerobot_scvla.testing.sim_so101_robot",
    "SimSO101RobotConfig": "lerobot_scvla.testing.sim_so101_robot",
}


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        import importlib

        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'lerobot_scvla.testing' has no attribute {name!r}")


__all__ = sorted(_EXPORTS)
