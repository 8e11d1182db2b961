"""``scvla-build-keyframes``: a ``lerobot-record`` recording to a keyframe dataset for the fast prompt.

* :mod:`.config`: the CLI's draccus config;
* :mod:`.source`: reads the recording's metadata and parquet files and checks them (camera, joints, videos);
* :mod:`.extract`: per episode, the keyframes and their end-effector poses (forward kinematics or EE
  features);
* :mod:`.summary`: the per-episode summary (printed, and saved as JSON);
* :mod:`.write`: the keyframe dataset, through LeRobot's writer.
"""
