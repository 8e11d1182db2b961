"""The slow system's experts, in the paper's roles (Section 3.2.2), seeing only an RGB-D view.

The slow system talks to them through :mod:`~lerobot_scvla.experts.base` (the ``Expert`` interface, what an
expert observes, its ``ExpertFeedback``) and :func:`~lerobot_scvla.experts.factory.make_expert`
(``--policy.experts.name``); :mod:`~lerobot_scvla.experts.geometric` holds the simple stand-ins (``depth``,
``repeat``). The learned experts:

* position (Where2Act's role): :class:`~lerobot_scvla.experts.position.PositionExpert`, a learned per-pixel
  actionability network and its top-k contact points; trained with ``scvla-train-position-expert``;
* rotation (AnyGrasp's role): :class:`~lerobot_scvla.experts.rotation.RotationExpert`, gripper rotations from
  the depth point cloud in a box around a contact point;
* reasoning (GPT-4V's role): :class:`~lerobot_scvla.experts.reasoning.ReasoningExpert`, numbered candidate
  points shown to any OpenAI-compatible chat-completions endpoint, with an offline rule when there is none;
* :class:`~lerobot_scvla.experts.learned.LearnedExpert`: the three behind the slow system's ``Expert``
  interface (``--policy.experts.name=learned``), and the experts' own zero-shot pose
  (``--policy.type=scvla_experts``).

Every expert reads an :class:`~lerobot_scvla.experts.views.RGBDView` (image, depth, intrinsics, extrinsics,
task): never segmentation, labels or simulator state. See ``docs/experts.md``.
"""
