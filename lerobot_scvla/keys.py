"""Every key SC-VLA's data and envs use: dataset features, env observations, ``info`` fields (one home).

Like LeRobot's ``lerobot/utils/constants.py``. Three vocabularies, named so they cannot be confused:

* **Features** (``FRONT`` ... ``CANDIDATE_SOURCE``, ``ACTION``): ``observation.*`` / ``action`` keys. The
  datasets store them and the env's observations carry the same names after ``lerobot-eval``'s renaming and
  SC-VLA's env processor step (depth included), so a policy sees one vocabulary in training and evaluation.
* **Dataset columns** (``FAILURE_ID``, ``CANDIDATE_INDEX``, ``SCENE_*``, ``DISPLACEMENT``): facts that are not
  ``observation.*`` on purpose, so that LeRobot's loader never hands them to a policy.
* **Env-only observations** (``OBS_*``): what the env adds after ``lerobot-eval``'s renaming (attempt index
  and budget, the scene's index and category, the oracle labels under ``--env.oracle_labels``), and the raw
  gym keys they come from (``RAW_*``, ``PIXELS*``); ``INFO_*`` are the ``info`` dict's fields.

Never labels or segmentation in observations: those go to ``info``, except under the explicit
``--env.oracle_labels`` flag, used only for labelled oracle ablations (``oracle.*`` keys).
"""

from __future__ import annotations

# ------------------------------------------------------------------------ features (datasets and env)
FRONT = "observation.images.front"
END_STATE = "observation.images.end_state"
DEPTH = "observation.images.depth"
INTRINSICS = "observation.camera.intrinsics"
EXTRINSICS = "observation.camera.extrinsics"
ATTEMPT_POSE = "observation.attempt.pose"
ATTEMPT_SUCCESS = "observation.attempt.success"
ATTEMPT_CAUSE = "observation.attempt.cause"
ATTEMPT_GRIPPER = "observation.attempt.gripper"
"""Keyframe fault datasets: the executed keyframe's gripper command (1 open, 0 closed)."""
CANDIDATES = "observation.expert.candidates"
CANDIDATE_SCORES = "observation.expert.scores"
CANDIDATE_MASK = "observation.expert.mask"
CANDIDATE_SOURCE = "observation.expert.source"
ACTION = "action"

RGB_KEYS = (FRONT, END_STATE)
IMAGE_KEYS = (FRONT, END_STATE, DEPTH)

# -------------------------------------------------------------------- dataset columns (not observations)
FAILURE_ID = "failure_id"
CANDIDATE_INDEX = "candidate_index"
SCENE_INDEX = "scene.index"
SCENE_CATEGORY = "scene.category"
SCENE_SPLIT = "scene.split"
SCENE_SEED = "scene.seed"
DISPLACEMENT = "attempt.displacement"

# ------------------------------------------------------------- env observations after lerobot-eval
OBS_ATTEMPT_INDEX = "observation.attempt.index"
OBS_ATTEMPT_MAX = "observation.attempt.max"
OBS_SCENE_INDEX = "observation.scene.index"
OBS_SCENE_CATEGORY = "observation.scene.category"
OBS_ORACLE_SUCCESS = "observation.oracle.success"
OBS_ORACLE_CAUSE = "observation.oracle.cause"
OBS_STATE_PLACEHOLDER = "observation.state"
OBS_DEPTH_AFTER_LEROBOT = "observation.depth"
"""Where ``lerobot-eval`` puts the raw depth; SC-VLA's env processor step moves it onto :data:`DEPTH`."""


OBS_STATE = "observation.state"
"""``sapien_keyframes``: the measured tool pose (in the action's frame) and the finger opening (0 shut .. 1
open), 10 floats (the articulated env's state is :data:`OBS_STATE_PLACEHOLDER`, the same key, all zeros)."""
OBS_KEYFRAME_TASK = "observation.keyframe.task"
"""``sapien_keyframes``: the task's index in ``lerobot_scvla.sim.keyframe_tasks.tasks.TASK_NAMES``."""
OBS_KEYFRAME_SEED = "observation.keyframe.seed"
"""``sapien_keyframes``: the seed the task's scene was built from."""
OBS_KEYFRAME_INDEX = "observation.keyframe.index"
"""``sapien_keyframes``: keyframes executed so far in this episode."""
OBS_KEYFRAME_MAX = "observation.keyframe.max"
"""``sapien_keyframes``: the episode's keyframe budget."""

# ------------------------------------------------------------------------- raw gym observation keys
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
RAW_KEYFRAME_TASK = "keyframe.task"
RAW_KEYFRAME_SEED = "keyframe.seed"
RAW_KEYFRAME_INDEX = "keyframe.index"
RAW_KEYFRAME_MAX = "keyframe.max"

# ------------------------------------------------------------------------------------------ info keys
INFO_SUCCESS = "is_success"
INFO_CAUSE = "failure_cause"
INFO_DISPLACEMENT = "displacement"
INFO_ATTEMPT = "attempt_index"
INFO_STOPPED = "stopped"
