"""``scvla-build-keyframe-demos``: the scripted demonstrations of the keyframe tasks as a LeRobotDataset.

* :mod:`.config`: the CLI's draccus config;
* :mod:`.record`: one demonstration through the ``sapien_keyframes`` env, frame by keyframe;
* :mod:`.build`: shards (one per task and range of seeds, each finalized and renamed into place, so a rerun
  resumes), LeRobot's ``aggregate_datasets``, the build record and the dataset card.
"""
