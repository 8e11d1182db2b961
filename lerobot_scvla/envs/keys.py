"""Observation keys of the ``sapien_articulated`` env, before and after ``lerobot-eval``'s renaming.

The raw gym observation is a dict; ``lerobot-eval``'s ``preprocess_observation`` maps ``pixels[name]`` to
``observation.images.<name>`` (uint8 HWC -> float CHW in [0, 1]) and any other array ``k`` to
``observation.<k>`` (float). Our env processor step then moves depth onto the dataset's key
(``observation.images.depth``, channel-first, metres), so that a policy sees the same names in training and
in evaluation.

Never labels or segmentation: those go to ``info``, except under the explicit ``--env.oracle_labels`` flag,
used only for labelled oracle ablations (``oracle.*`` keys).
"""

from __future__ import annotations

from lerobot_scvla import schema

# Raw keys of the gym observation dict.
PIXELS = "pixels"
PIXELS_FRONT = "front"
PIXELS_END_STATE = "end_state"
RAW_DEPTH = "depth"
RAW_INTRINSICS = "camera.intrinsics"
RAW_EXTRINSICS = "camera.extrinsics"
RAW_ATTEMPT_INDEX = "attempt.index"
RAW_ATTEMPT_MAX = "attempt.max"
RAW_ATTEMPT_POSE = "attempt.pose"
RAW_SCENE_INDEX = "scene.index"
RAW_SCENE_CATEGORY = "scene.category"
RAW_ORACLE_SUCCESS = "oracle.success"
RAW_ORACLE_CAUSE = "oracle.cause"
RAW_STATE_PLACEHOLDER = "agent_pos"

# Keys after lerobot-eval's preprocess_observation (and, for depth, after our env processor step).
FRONT = schema.FRONT
END_STATE = schema.END_STATE
DEPTH = schema.DEPTH
DEPTH_AFTER_LEROBOT = "observation.depth"
INTRINSICS = schema.INTRINSICS
EXTRINSICS = schema.EXTRINSICS
ATTEMPT_POSE = schema.ATTEMPT_POSE
ATTEMPT_INDEX = "observation.attempt.index"
ATTEMPT_MAX = "observation.attempt.max"
SCENE_INDEX = "observation.scene.index"
SCENE_CATEGORY = "observation.scene.category"
ORACLE_SUCCESS = "observation.oracle.success"
ORACLE_CAUSE = "observation.oracle.cause"
STATE_PLACEHOLDER = "observation.state"

# info keys.
INFO_SUCCESS = "is_success"
INFO_CAUSE = "failure_cause"
INFO_DISPLACEMENT = "displacement"
INFO_ATTEMPT = "attempt_index"
INFO_STOPPED = "stopped"
