"""SC-VLA dataset builders: SAPIEN success / failure / correction samples as LeRobotDatasets (v3.0).

``build_dataset(BuildDatasetConfig(...)) -> Path`` builds (or resumes) a dataset; the CLIs are
``scvla-build-dataset``, ``scvla-push-dataset`` and ``scvla-relabel-dataset``. See ``docs/datasets.md``.
"""

from dataset_builders.build import build_dataset
from dataset_builders.config import BuildDatasetConfig, CandidateNoiseConfig, SamplingConfig

__all__ = ["BuildDatasetConfig", "CandidateNoiseConfig", "SamplingConfig", "build_dataset"]
