"""SC-VLA's own processor steps, registered by name so saved pipelines reload (``--policy.path``, eval).

Pre-processing (see :func:`lerobot_scvla.policy.processor_scvla.make_scvla_pre_post_processors`)::

    rename -> batch -> resize RGB -> device -> pack poses -> normalize -> unpack poses -> render prompts
    -> tokenize prompts (:mod:`lerobot_scvla.policy.processor_tokenizer`)

* :class:`PackPosesStep` / :class:`UnpackPosesStep` put the attempt pose, the expert candidates and two
  reference rows (all zeros, all ones) beside the ``action`` for the duration of LeRobot's normalizer, so they
  are normalized with exactly the action statistics the normalizer holds (even after ``--policy.path``
  fine-tuning swaps in a new dataset's statistics). The reference rows give the normalizer's affine map
  ``x -> scale * x + offset``, which the policy needs to normalize poses it makes itself (expert candidates).
* :class:`PromptStep` renders every prompt family a frame supports, and its answer when the frame has labels,
  from the numeric facts (:mod:`lerobot_scvla.policy.text.prompts`).

Post-processing: ``unnormalize -> stop pose / orthonormalize -> cpu``. The policy marks "the task is done,
stop" with NaN rows; :class:`StopPoseStep` turns them into :data:`lerobot_scvla.pose.STOP_POSE` (up exactly
zero) after unnormalizing, and orthonormalizes every other pose.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, override

import numpy as np
import torch
import torch.nn.functional as F  # noqa: N812
from lerobot.configs import PipelineFeatureType, PolicyFeature
from lerobot.lerobot_types import EnvTransition, TransitionKey
from lerobot.processor import ProcessorStep, ProcessorStepRegistry

from lerobot_scvla import keys
from lerobot_scvla import pose as pose_lib
from lerobot_scvla.experts.configuration_experts import METRES_PER_DEPTH_UNIT
from lerobot_scvla.policy import contact_surface
from lerobot_scvla.policy.text import pose_text, prompts
from lerobot_scvla.schema import FailureCause

# Keys the pre-processor adds (observation.* so LeRobot's converters keep them).
POSE_SCALE = "observation.scvla.pose_scale"
POSE_OFFSET = "observation.scvla.pose_offset"
ATTEMPT_POSE_NORMALIZED = "observation.scvla.attempt_pose"
CANDIDATES_NORMALIZED = "observation.scvla.candidates"
# Complementary-data keys.
PACK_INFO = "scvla.pack"
PROMPTS = "scvla.prompts"
"""Per frame: ``{family: {"text": prompt, "answer": slot values or None}}``."""
CANDIDATE_INDEX_KEYS = (keys.CANDIDATE_INDEX, "observation.expert.candidate_index")


def _complementary(transition: EnvTransition) -> dict[str, Any]:
    return dict(transition.get(TransitionKey.COMPLEMENTARY_DATA) or {})


def _batched_rows(value: torch.Tensor, batch: int, dim: int = pose_lib.POSE_DIM) -> torch.Tensor:
    """``(B, dim)`` or ``(B, K, dim)`` (or unbatched) -> ``(B, R, dim)``."""
    value = torch.as_tensor(value)
    if value.ndim == 1:
        value = value[None]
    if value.ndim == 2 and value.shape[0] == batch and value.shape[-1] == dim:
        value = value[:, None, :]
    return value.reshape(batch, -1, dim)


def _padded(rows: torch.Tensor, width: int) -> torch.Tensor:
    """Pose rows ``(B, R, 9)`` padded with zeros to the action's width (the 7-DoF action's gripper column)."""
    if rows.shape[-1] == width:
        return rows
    return torch.cat([rows, rows.new_zeros(*rows.shape[:-1], width - rows.shape[-1])], dim=-1)


def _batch_size(transition: EnvTransition) -> int | None:
    action = transition.get(TransitionKey.ACTION)
    if isinstance(action, torch.Tensor):
        return 1 if action.ndim == 1 else int(action.shape[0])
    obs = transition.get(TransitionKey.OBSERVATION) or {}
    for value in obs.values():
        if isinstance(value, torch.Tensor) and value.ndim >= 1:
            return int(value.shape[0])
    return None


@ProcessorStepRegistry.register(name="scvla_resize_images")
@dataclass
class ResizeImagesStep(ProcessorStep):
    """Resizes the RGB images the model reads to ``size`` x ``size`` (depth is left alone for the expert).

    Attributes:
        keys: observation keys of RGB images (``(B, 3, H, W)`` floats in [0, 1]).
        size: output height and width.
    """

    keys: list[str] = field(default_factory=lambda: list(keys.RGB_KEYS))
    size: int = 128

    @override
    def __call__(self, transition: EnvTransition) -> EnvTransition:
        obs = transition.get(TransitionKey.OBSERVATION)
        if not obs:
            return transition
        obs = dict(obs)
        for key in self.keys:
            img = obs.get(key)
            if not isinstance(img, torch.Tensor) or tuple(img.shape[-2:]) == (self.size, self.size):
                continue
            squeeze = img.ndim == 3
            x = img[None] if squeeze else img
            x = F.interpolate(x.float(), size=(self.size, self.size), mode="bilinear", antialias=True)
            x = x.clamp(0.0, 1.0)
            obs[key] = x[0] if squeeze else x
        new = transition.copy()
        new[TransitionKey.OBSERVATION] = obs
        return new

    @override
    def get_config(self) -> dict[str, Any]:
        return {"keys": list(self.keys), "size": self.size}

    @override
    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        out = {k: dict(v) for k, v in features.items()}
        obs = out.get(PipelineFeatureType.OBSERVATION, {})
        for key in self.keys:
            if key in obs:
                ft = obs[key]
                obs[key] = PolicyFeature(type=ft.type, shape=(ft.shape[0], self.size, self.size))
        return out


class SameFeaturesStep(ProcessorStep):
    """A step that changes values, not the pipeline's features (shapes and keys)."""

    @override
    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        return features


@ProcessorStepRegistry.register(name="scvla_pack_poses")
@dataclass
class PackPosesStep(SameFeaturesStep):
    """Stacks ``[action, zeros, ones, attempt pose, candidates...]`` in the action slot (before normalizing).

    Attributes:
        attempt_key: the executed pose of the last attempt.
        candidates_key: the padded expert candidates.
        action_dim: the action's width: 9, or 10 for the 7-DoF action (pose rows get a zero gripper column,
            which :class:`UnpackPosesStep` drops again). A training action of another width is adopted: a
            9-float checkpoint fine-tuned on a 7-DoF keyframe dataset (``lerobot-train --policy.path``)
            saves a processor that packs 10 floats, as its normalizer's new statistics do.
    """

    attempt_key: str = keys.ATTEMPT_POSE
    candidates_key: str = keys.CANDIDATES
    action_dim: int = pose_lib.POSE_DIM

    @override
    def __call__(self, transition: EnvTransition) -> EnvTransition:
        batch = _batch_size(transition)
        if batch is None:
            return transition
        obs = transition.get(TransitionKey.OBSERVATION) or {}
        action = transition.get(TransitionKey.ACTION)
        ref = next((v for v in (action, *obs.values()) if isinstance(v, torch.Tensor)), None)
        device = ref.device if ref is not None else torch.device("cpu")
        dtype = torch.float32
        rows: list[torch.Tensor] = []
        has_action = isinstance(action, torch.Tensor)
        if has_action and action.shape[-1] in (pose_lib.POSE_DIM, pose_lib.POSE_DIM + 1):
            self.action_dim = int(action.shape[-1])
        width = self.action_dim
        rows.append(
            _batched_rows(action, batch, width).to(device, dtype)
            if has_action
            else torch.zeros(batch, 1, width, device=device, dtype=dtype)
        )
        rows.append(torch.zeros(batch, 1, width, device=device, dtype=dtype))
        rows.append(torch.ones(batch, 1, width, device=device, dtype=dtype))
        has_attempt = isinstance(obs.get(self.attempt_key), torch.Tensor)
        if has_attempt:
            rows.append(_padded(_batched_rows(obs[self.attempt_key], batch).to(device, dtype), width))
        n_candidates = 0
        if isinstance(obs.get(self.candidates_key), torch.Tensor):
            cand = _padded(_batched_rows(obs[self.candidates_key], batch).to(device, dtype), width)
            n_candidates = int(cand.shape[1])
            rows.append(cand)
        comp = _complementary(transition)
        comp[PACK_INFO] = {
            "has_action": has_action,
            "action_shape": list(action.shape) if has_action else None,
            "has_attempt": has_attempt,
            "n_candidates": n_candidates,
        }
        new = transition.copy()
        new[TransitionKey.ACTION] = torch.cat(rows, dim=1)
        new[TransitionKey.COMPLEMENTARY_DATA] = comp
        return new

    @override
    def get_config(self) -> dict[str, Any]:
        return {
            "attempt_key": self.attempt_key,
            "candidates_key": self.candidates_key,
            "action_dim": self.action_dim,
        }


@ProcessorStepRegistry.register(name="scvla_unpack_poses")
@dataclass
class UnpackPosesStep(SameFeaturesStep):
    """Undoes :class:`PackPosesStep` after the normalizer and exposes the normalized poses and affine map."""

    @override
    def __call__(self, transition: EnvTransition) -> EnvTransition:
        comp = _complementary(transition)
        info = comp.pop(PACK_INFO, None)
        if info is None:
            return transition
        packed = transition[TransitionKey.ACTION]
        obs = dict(transition.get(TransitionKey.OBSERVATION) or {})
        pose = slice(0, pose_lib.POSE_DIM)  # the 7-DoF action's gripper column is not a pose's
        offset = packed[:, 1, pose]
        obs[POSE_OFFSET] = offset
        obs[POSE_SCALE] = packed[:, 2, pose] - offset
        row = 3
        if info["has_attempt"]:
            obs[ATTEMPT_POSE_NORMALIZED] = packed[:, row, pose]
            row += 1
        if info["n_candidates"]:
            obs[CANDIDATES_NORMALIZED] = packed[:, row : row + info["n_candidates"], pose]
        new = transition.copy()
        new[TransitionKey.ACTION] = packed[:, 0].reshape(info["action_shape"]) if info["has_action"] else None
        new[TransitionKey.OBSERVATION] = obs
        new[TransitionKey.COMPLEMENTARY_DATA] = comp
        return new


def quantize_tensor(x: torch.Tensor) -> np.ndarray:
    """Bins of normalized values (:func:`lerobot_scvla.policy.text.pose_text.quantize`, exact, on the CPU)."""
    return pose_text.quantize(x.detach().to("cpu", torch.float64).numpy())


def nearest_candidate(
    action: torch.Tensor, candidates: torch.Tensor, mask: torch.Tensor | None
) -> tuple[torch.Tensor, torch.Tensor]:
    """Index of the candidate nearest to each action (normalized space) and whether any candidate is valid.

    The dataset's ``candidate_index`` does not reach a policy (LeRobot's batch converter keeps only
    ``observation.*``, ``action`` and a fixed set of keys), and a frame's ``action`` is the verified
    correction of its candidate, so the nearest valid candidate stands in for it.
    """
    dist = (candidates - action[:, None, :]).square().sum(-1)
    valid = torch.ones_like(dist, dtype=torch.bool) if mask is None else mask.reshape(dist.shape).bool()
    dist = dist.masked_fill(~valid, float("inf"))
    return dist.argmin(dim=1), valid.any(dim=1)


def _flat_int(value: Any, batch: int) -> list[int] | None:
    if not isinstance(value, torch.Tensor):
        return None
    return [int(v) for v in value.reshape(batch, -1)[:, 0].tolist()]


def _tasks(comp: dict[str, Any], batch: int) -> list[str]:
    task = comp.get("task")
    if isinstance(task, str):
        task = [task] * batch
    if not isinstance(task, (list, tuple)) or len(task) != batch:
        raise ValueError(
            "SC-VLA's prompts need the plain task string per frame (`task`, e.g. 'open the drawer'); "
            f"got {task!r}."
        )
    return [str(t) for t in task]


@ProcessorStepRegistry.register(name="scvla_prompt_processor")
@dataclass
class PromptStep(SameFeaturesStep):
    """Renders each frame's prompt families (and answers where labels exist) from its numeric facts.

    Which families a frame gets:

    * ``fast``: always (answer: the ``action`` bins);
    * ``detect`` and ``cause``: when the frame has an attempt pose and an end-state image (answers:
      ``yes``/``no`` from ``attempt.success``; the cause only for failures whose cause is position, rotation
      or both);
    * ``correct``: for labelled failures with a valid expert candidate (the candidate of the frame's
      correction: ``candidate_index`` when it reaches the processor, else the nearest to ``action``).

    At inference (no ``action``) only prompts are rendered; the policy renders the correction prompt itself
    from its experts' candidates.

    Keyframe frames (``keyframes``: a 7-DoF action, ``scvla-build-keyframe-faults``) ask detection whether
    the task can still finish after the keyframe, answer the cause among position, rotation and gripper, and
    correct without an expert candidate (the answer is the demonstrator's keyframe).

    With ``keyframe_steps``, the fast prompt names the frame's keyframe step
    (``observation.keyframe.index``, the keyframes run before it; :func:`prompts.render_fast_prompt`); the
    policy shifts it by the corrections it has sent in the episode (each spends a keyframe).

    Attributes:
        end_state_key: the end-state image (its presence enables detection and cause).
        keyframes: render the keyframe prompts. Turned on by the first training action of 10 floats (a
            9-float checkpoint fine-tuned on a keyframe dataset saves a processor that renders them).
        step_prompts: whether ``keyframe_steps`` may turn on (``--policy.ablations.keyframe_step``).
        keyframe_steps: name the keyframe step in the fast prompt. Turned on by the first training batch of
            keyframes that carries ``observation.keyframe.index`` (the keyframe builders' datasets); a
            checkpoint trained without the column keeps the paper's fast prompt, even where the env
            observes the index.
        cause_surface: the cause prompt quotes the surface at the executed contact, fitted to
            ``depth_key`` (:mod:`lerobot_scvla.policy.contact_surface`; ``--policy.ablations.cause_surface``;
            articulated tasks only).
        depth_key: the depth image of the surface fit.
        depth_unit: its unit as loaded, ``m`` or ``mm``.
        intrinsics_key: the depth image's camera matrix.
    """

    end_state_key: str = keys.END_STATE
    keyframes: bool = False
    step_prompts: bool = True
    keyframe_steps: bool = False
    cause_surface: bool = False
    depth_key: str = keys.DEPTH
    depth_unit: str = "m"
    intrinsics_key: str = keys.INTRINSICS

    @override
    def __call__(self, transition: EnvTransition) -> EnvTransition:
        batch = _batch_size(transition)
        if batch is None:
            return transition
        obs = transition.get(TransitionKey.OBSERVATION) or {}
        comp = _complementary(transition)
        tasks = _tasks(comp, batch)
        action = transition.get(TransitionKey.ACTION)
        has_action = isinstance(action, torch.Tensor)
        if has_action and action.shape[-1] == pose_lib.POSE_DIM + 1:
            self.keyframes = True
        keyframe = self.keyframes
        step_obs = obs.get(keys.OBS_KEYFRAME_INDEX)
        if keyframe and self.step_prompts and has_action and isinstance(step_obs, torch.Tensor):
            self.keyframe_steps = True
        steps = _flat_int(step_obs, batch) if keyframe and self.keyframe_steps else None
        if steps is None and keyframe and self.keyframe_steps:
            raise ValueError(
                f"This checkpoint's fast prompt names the keyframe step, but the batch has no "
                f"`{keys.OBS_KEYFRAME_INDEX}`: run it in --env.type=sapien_keyframes or pass keyframe frames "
                "from scvla-build-keyframe-demos / scvla-build-keyframe-faults."
            )
        causes = prompts.answered_causes(keyframe)
        action_bins = quantize_tensor(action.reshape(batch, -1)) if has_action else None
        attempt = obs.get(ATTEMPT_POSE_NORMALIZED)
        attempt_bins = quantize_tensor(attempt) if isinstance(attempt, torch.Tensor) else None
        slow_inputs = attempt_bins is not None and isinstance(obs.get(self.end_state_key), torch.Tensor)
        success = _flat_int(obs.get(keys.ATTEMPT_SUCCESS), batch)
        cause = _flat_int(obs.get(keys.ATTEMPT_CAUSE), batch)
        gripper = obs.get(keys.ATTEMPT_GRIPPER) if keyframe else None
        gripper_open = (
            (gripper.reshape(batch, -1)[:, 0] > 0.5).tolist() if isinstance(gripper, torch.Tensor) else None
        )
        cand_bins, cand_index, cand_valid = self._candidates(obs, comp, action, batch)
        surface = (
            self._surface_bins(obs, batch) if slow_inputs and self.cause_surface and not keyframe else None
        )

        rendered: list[dict[str, dict[str, Any]]] = []
        for i in range(batch):
            task = tasks[i]
            families: dict[str, dict[str, Any]] = {
                prompts.FAST: {
                    "text": prompts.render_fast_prompt(task, steps[i] if steps is not None else None),
                    "answer": prompts.pose_answer(action_bins[i]) if action_bins is not None else None,
                    "step": steps[i] if steps is not None else None,
                }
            }
            if slow_inputs:
                quoted = gripper_open[i] if gripper_open is not None else None
                labelled = success is not None
                failed = labelled and success[i] == 0
                frame_cause = FailureCause(cause[i]) if cause is not None and failed else None
                answerable = frame_cause in causes
                families[prompts.DETECT] = {
                    "text": prompts.render_detect_prompt(task, attempt_bins[i], keyframe, quoted),
                    "answer": prompts.detect_answer(success[i] == 1) if labelled else None,
                }
                families[prompts.CAUSE] = {
                    "text": prompts.render_cause_prompt(
                        task, attempt_bins[i], keyframe, quoted, False if surface is None else surface[i]
                    ),
                    "answer": prompts.cause_answer(frame_cause, keyframe) if answerable else None,
                }
                if keyframe and answerable and action_bins is not None:
                    families[prompts.CORRECT] = {
                        "text": prompts.render_keyframe_correct_prompt(
                            task, attempt_bins[i], frame_cause, quoted
                        ),
                        "answer": prompts.pose_answer(action_bins[i]),
                    }
                elif answerable and action_bins is not None and cand_bins is not None and cand_valid[i]:
                    families[prompts.CORRECT] = {
                        "text": prompts.render_correct_prompt(
                            task, attempt_bins[i], frame_cause, cand_bins[i, cand_index[i]]
                        ),
                        "answer": prompts.pose_answer(action_bins[i]),
                    }
            rendered.append(families)
        comp[PROMPTS] = rendered
        new = transition.copy()
        new[TransitionKey.COMPLEMENTARY_DATA] = comp
        return new

    def _surface_bins(self, obs: dict[str, Any], batch: int) -> list[list[int] | None]:
        """Per row, the bins of the surface at the executed contact (``None`` where no plane fits)."""
        missing = [k for k in (self.depth_key, self.intrinsics_key, keys.ATTEMPT_POSE) if k not in obs]
        if missing:
            raise ValueError(
                "The cause prompt quotes the surface at the contact (--policy.ablations.cause_surface=true), "
                f"which needs {', '.join(missing)}; the batch lacks them. Train on a dataset of the "
                "library's builders (they store depth and intrinsics) or turn the option off."
            )
        to_m = METRES_PER_DEPTH_UNIT[self.depth_unit]
        depth = (
            obs[self.depth_key]
            .detach()
            .to("cpu", torch.float32)
            .reshape(batch, *obs[self.depth_key].shape[-2:])
        )
        intr = obs[self.intrinsics_key].detach().to("cpu", torch.float64).reshape(batch, 3, 3)
        ext = obs.get(keys.EXTRINSICS)
        ext = (
            ext.detach().to("cpu", torch.float64).reshape(batch, 3, 4)
            if isinstance(ext, torch.Tensor)
            else None
        )
        pose = obs[keys.ATTEMPT_POSE].detach().to("cpu", torch.float64).reshape(batch, -1)
        scale = obs[POSE_SCALE].detach().to("cpu", torch.float64).reshape(batch, -1)
        offset = obs[POSE_OFFSET].detach().to("cpu", torch.float64).reshape(batch, -1)
        out: list[list[int] | None] = []
        for i in range(batch):
            up = contact_surface.contact_surface_up(
                depth[i].numpy() * to_m,
                intr[i].numpy(),
                pose[i].numpy(),
                None if ext is None else ext[i].numpy(),
            )
            out.append(contact_surface.surface_up_bins(up, scale[i].numpy(), offset[i].numpy()))
        return out

    @staticmethod
    def _candidates(
        obs: dict[str, Any], comp: dict[str, Any], action: Any, batch: int
    ) -> tuple[np.ndarray | None, list[int], list[bool]]:
        cand = obs.get(CANDIDATES_NORMALIZED)
        if not isinstance(cand, torch.Tensor) or not isinstance(action, torch.Tensor):
            return None, [], []
        mask = obs.get(keys.CANDIDATE_MASK)
        mask = mask.reshape(batch, -1).bool() if isinstance(mask, torch.Tensor) else None
        given = next(
            (_flat_int(src.get(k), batch) for src in (comp, obs) for k in CANDIDATE_INDEX_KEYS if k in src),
            None,
        )
        if given is not None:
            k = cand.shape[1]
            index = [min(max(g, 0), k - 1) for g in given]
            valid = [g >= 0 and (mask is None or bool(mask[i, index[i]])) for i, g in enumerate(given)]
        else:
            pose = action.reshape(batch, -1)[:, : pose_lib.POSE_DIM]
            idx, ok = nearest_candidate(pose.float(), cand.float(), mask)
            index, valid = idx.tolist(), ok.tolist()
        return quantize_tensor(cand), index, valid

    @override
    def get_config(self) -> dict[str, Any]:
        return {
            "end_state_key": self.end_state_key,
            "keyframes": self.keyframes,
            "step_prompts": self.step_prompts,
            "keyframe_steps": self.keyframe_steps,
            "cause_surface": self.cause_surface,
            "depth_key": self.depth_key,
            "depth_unit": self.depth_unit,
            "intrinsics_key": self.intrinsics_key,
        }


@ProcessorStepRegistry.register(name="scvla_stop_pose")
@dataclass
class StopPoseStep(SameFeaturesStep):
    """After unnormalizing: NaN rows (the policy's "done, stop") -> the stop pose; other rows orthonormalized.

    A 7-DoF action (10 floats) is handled on its pose; its ``gripper_open`` is kept (1, open, on a stop row).

    Attributes:
        orthonormalize: normalize up and Gram-Schmidt forward against it (:func:`lerobot_scvla.pose.
            orthonormalize`), as the env also does before executing.
    """

    orthonormalize: bool = True

    @override
    def __call__(self, transition: EnvTransition) -> EnvTransition:
        action = transition.get(TransitionKey.ACTION)
        widths = (pose_lib.POSE_DIM, pose_lib.POSE_DIM + 1)
        if not isinstance(action, torch.Tensor) or action.shape[-1] not in widths:
            return transition
        full = action.reshape(-1, action.shape[-1])
        flat = full[:, : pose_lib.POSE_DIM]
        stop = torch.isnan(flat).any(dim=-1)
        out = flat.clone()
        if self.orthonormalize:
            arr = flat.detach().to("cpu", torch.float64).numpy()
            up_ok = np.linalg.norm(np.nan_to_num(arr[:, pose_lib.UP]), axis=-1) > 1e-8
            todo = (~stop.cpu().numpy()) & up_ok
            if todo.any():
                fixed = pose_lib.orthonormalize(arr[todo])
                out[torch.as_tensor(todo, device=out.device)] = torch.as_tensor(
                    fixed, dtype=out.dtype, device=out.device
                )
        out[stop] = torch.as_tensor(pose_lib.STOP_POSE, dtype=out.dtype, device=out.device)
        if full.shape[-1] > pose_lib.POSE_DIM:
            gripper = full[:, pose_lib.POSE_DIM :].clone()
            gripper[torch.isnan(gripper)] = 1.0
            out = torch.cat([out, gripper], dim=-1)
        new = transition.copy()
        new[TransitionKey.ACTION] = out.reshape(action.shape)
        return new

    @override
    def get_config(self) -> dict[str, Any]:
        return {"orthonormalize": self.orthonormalize}


__all__ = [
    "ATTEMPT_POSE_NORMALIZED",
    "CANDIDATES_NORMALIZED",
    "POSE_OFFSET",
    "POSE_SCALE",
    "PROMPTS",
    "PackPosesStep",
    "PromptStep",
    "ResizeImagesStep",
    "SameFeaturesStep",
    "StopPoseStep",
    "UnpackPosesStep",
    "nearest_candidate",
    "quantize_tensor",
]
