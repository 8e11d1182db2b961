"""The entity-path layout of SC-VLA recordings (the blueprint and the tests read the same names).

::

    world                           ViewCoordinates (right-handed, z up); every 3-D entity is in this frame
    world/camera                    Transform3D camera→world (from the extrinsics)
    world/camera/front              Pinhole (intrinsics) + Image: RGB before the attempt(s)
    world/camera/front/affordance   SegmentationImage: the target's affordance region, where known
    world/camera/front/heatmap      Image (RGBA): the position expert's heat map, where known
    world/camera/front/poses/<n>/point   Points2D: pose <n>'s contact point projected on the image (labelled)
    world/camera/front/poses/<n>/arrows  Arrows2D: its up (outcome colour) and forward (system colour) arrows
    world/camera/front/candidates/<source>   Points2D: candidate contact points, labelled with their scores
    world/camera/end_state          Pinhole + Image: RGB after the (current) attempt
    world/camera/end_state/pose/{point,arrows}   the current attempt's pose on the end state
    world/camera/depth              Pinhole + DepthImage (metres)
    world/points                    Points3D: the point cloud from depth + intrinsics, RGB coloured
    world/affordance                Points3D: the cloud's points on the affordance region
    world/poses/<n>/point           Points3D: the contact point, labelled (colour: outcome)
    world/poses/<n>/up              Arrows3D at the contact point (colour: outcome)
    world/poses/<n>/forward         Arrows3D at the contact point (colour: system)
    world/poses/<n>/touch           Points3D: where the re-executed approach touched (rollouts)
    world/candidates/<source>       Arrows3D: candidate poses' up directions, labelled with their scores
    text/summary                    TextDocument: task, scene, outcome, notes
    text/attempt                    TextDocument per attempt: pose, outcome, cause, prompts and answers
    log                             TextLog: one line per prompt, answer, expert call and outcome
    curves/<name>                   Scalars: displacement, success, policy seconds, ...

``<n>`` is ``attempt_<k>`` or ``action`` (a dataset's verified pose). A plain LeRobot dataset keeps its own
keys: ``observation.images.*`` as images, vector features as scalars at their key, the task at ``task``.
"""

from __future__ import annotations

WORLD = "world"
CAMERA = "world/camera"
FRONT = "world/camera/front"
END_STATE = "world/camera/end_state"
DEPTH = "world/camera/depth"
AFFORDANCE_2D = f"{FRONT}/affordance"
HEATMAP = f"{FRONT}/heatmap"
FRONT_POSES = f"{FRONT}/poses"
FRONT_CANDIDATES = f"{FRONT}/candidates"
END_STATE_POSE = f"{END_STATE}/pose"
CLOUD = "world/points"
AFFORDANCE_3D = "world/affordance"
POSES = "world/poses"
CANDIDATES = "world/candidates"
TEXT = "text"
SUMMARY = "text/summary"
ATTEMPT_TEXT = "text/attempt"
LOG = "log"
CURVES = "curves"
TASK = "task"

ATTEMPT_TIMELINE = "attempt"
FRAME_TIMELINE = "frame_index"


def pose_name(index: int | None) -> str:
    """``attempt_<k>``, or ``action`` for ``None`` (a dataset's verified pose)."""
    return "action" if index is None else f"attempt_{index}"


def pose_3d(name: str) -> str:
    """``world/poses/<name>``: the 3-D arrows of one pose."""
    return f"{POSES}/{name}"


def pose_2d(name: str) -> str:
    """``world/camera/front/poses/<name>``: one pose projected on the front image."""
    return f"{FRONT_POSES}/{name}"
