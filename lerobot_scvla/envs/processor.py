"""The env processor step: maps ``lerobot-eval``'s observation keys onto the dataset's.

``lerobot-eval``'s ``preprocess_observation`` turns our raw ``depth`` array into ``observation.depth``
(``B×H×W×1`` float, metres). The dataset stores depth as the image feature ``observation.images.depth``,
which LeRobot loads channel-first (``B×1×H×W``). This step renames and permutes it, so a policy trained on
our datasets sees the same key, layout and unit in evaluation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from lerobot.configs import FeatureType, PipelineFeatureType, PolicyFeature
from lerobot.processor import ObservationProcessorStep, ProcessorStepRegistry

from lerobot_scvla import keys


@ProcessorStepRegistry.register(name="sapien_observation_processor")
@dataclass
class SapienObservationStep(ObservationProcessorStep):
    """Moves ``observation.depth`` (``B×H×W×1``) to ``observation.images.depth`` (``B×1×H×W``, metres)."""

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        """Renames and permutes the depth map; leaves every other key as it is."""
        if keys.OBS_DEPTH_AFTER_LEROBOT in observation:
            depth = observation.pop(keys.OBS_DEPTH_AFTER_LEROBOT)
            if depth.dim() == 3:  # an unbatched H×W×1
                depth = depth.unsqueeze(0)
            if depth.shape[-1] != 1:
                raise ValueError(f"Expected depth of shape B×H×W×1, got {tuple(depth.shape)}.")
            observation[keys.DEPTH] = depth.permute(0, 3, 1, 2).contiguous().float()
        return observation

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        """Declares the renamed depth feature (channel-first)."""
        out = {ft: dict(feats) for ft, feats in features.items()}
        obs = out.get(PipelineFeatureType.OBSERVATION, {})
        if keys.OBS_DEPTH_AFTER_LEROBOT in obs:
            h, w, c = obs.pop(keys.OBS_DEPTH_AFTER_LEROBOT).shape
            obs[keys.DEPTH] = PolicyFeature(type=FeatureType.VISUAL, shape=(c, h, w))
        return out
