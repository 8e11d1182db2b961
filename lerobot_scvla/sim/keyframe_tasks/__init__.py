"""Closed-loop keyframe tasks (SAPIEN analogs of RLBench tasks) with a floating two-finger gripper.

* :mod:`~lerobot_scvla.sim.keyframe_tasks.gripper`: the floating parallel-jaw gripper.
* :mod:`~.close_box`, :mod:`~.take_usb_out`, :mod:`~.close_fridge`, :mod:`~.toilet_seat_down`,
  :mod:`~.unplug_charger`: the tasks (seeded builders, success conditions, ground-truth geometry); ``tasks``
  names them.
* :mod:`~lerobot_scvla.sim.keyframe_tasks.demonstrator`: the scripted keyframes of each task.
* :mod:`~lerobot_scvla.sim.keyframe_tasks.executor`: runs keyframes and records the dense trajectory.
* :mod:`~lerobot_scvla.sim.keyframe_tasks.rule_check`: feeds that trajectory to the library's keyframe rule.

* :mod:`~lerobot_scvla.sim.keyframe_tasks.codec`: the 7-DoF keyframe action in the camera or world frame.
* :mod:`~lerobot_scvla.sim.keyframe_tasks.keyframe_world`: one scene with the gripper, a task, and (for the
  ``sapien_keyframes`` env) the floor and camera; :mod:`~.visuals` gives the collision boxes visuals.

The tasks, demonstrators and executor are physics-only, so they run without a render device; only
``keyframe_world`` with rendering on needs one.
"""
