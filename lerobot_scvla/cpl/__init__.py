"""Continuous policy learning (CPL): the fast system learns from the slow system's successful corrections.

``scvla-cpl --policy.path=<checkpoint> --rounds=4 --output_dir=<dir>`` (:mod:`lerobot_scvla.cpl.cli`), or from
Python::

    from lerobot_scvla.cpl import CPLConfig, run_cpl
    results = run_cpl(CPLConfig(policy=CPLPolicyConfig(path=ckpt), output_dir=out, rounds=4))

See ``docs/cpl.md``.
"""

from lerobot_scvla.cpl.configuration_cpl import CPLConfig, CPLPolicyConfig, CPLScenesConfig
from lerobot_scvla.cpl.loop import run_cpl

__all__ = ["CPLConfig", "CPLPolicyConfig", "CPLScenesConfig", "run_cpl"]
