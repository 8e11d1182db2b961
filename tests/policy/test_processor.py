import numpy as np
import pytest
import torch

from lerobot_scvla import keys, schema
from lerobot_scvla import pose as pose_lib
from lerobot_scvla.policy import processor_steps as steps
from lerobot_scvla.policy.text import pose_text, prompts
from tests.policy.conftest import env_observation, frame_indices, raw_batch


def _minmax(dataset, x):
    stats = dataset.meta.stats["action"]
    lo, hi = np.asarray(stats["min"], np.float64), np.asarray(stats["max"], np.float64)
    return 2 * (np.asarray(x, np.float64) - lo) / (hi - lo) - 1


def test_pipeline_keeps_the_registry_steps(small_policy):
    _, pre, post = small_policy
    names = [s.__class__._registry_name for s in pre.steps]
    for name in ("rename_observations_processor", "normalizer_processor", "device_processor"):
        assert name in names
    assert [s.__class__._registry_name for s in post.steps][:2] == [
        "unnormalizer_processor",
        "scvla_stop_pose",
    ]
    normalizer = next(s for s in pre.steps if s.__class__._registry_name == "normalizer_processor")
    assert not set(schema.EXCLUDED_FROM_NORMALIZATION) & set(normalizer.normalize_observation_keys)


def test_action_attempt_and_candidates_share_the_action_statistics(small_policy, dataset):
    _, pre, _ = small_policy
    idx = list(range(len(dataset)))[:10]
    raw = raw_batch(dataset, idx)
    out = pre(dict(raw))
    np.testing.assert_allclose(out["action"].numpy(), _minmax(dataset, raw["action"]), atol=1e-5)
    np.testing.assert_allclose(
        out[steps.ATTEMPT_POSE_NORMALIZED].numpy(), _minmax(dataset, raw[keys.ATTEMPT_POSE]), atol=1e-5
    )
    np.testing.assert_allclose(
        out[steps.CANDIDATES_NORMALIZED].numpy(),
        _minmax(dataset, raw[keys.CANDIDATES].reshape(len(idx), -1, 9)),
        atol=1e-5,
    )
    # The affine map the policy uses for its own poses (expert candidates) is the normalizer's.
    affine = raw["action"].numpy() * out[steps.POSE_SCALE].numpy() + out[steps.POSE_OFFSET].numpy()
    np.testing.assert_allclose(affine, out["action"].numpy(), atol=1e-5)
    # Geometry and labels are untouched.
    for key in (keys.INTRINSICS, keys.ATTEMPT_POSE, keys.ATTEMPT_SUCCESS, keys.CANDIDATE_MASK):
        torch.testing.assert_close(out[key], raw[key])


def test_a_success_quotes_its_own_action_bins(small_policy, dataset):
    _, pre, _ = small_policy
    i = frame_indices(dataset)["success"][0]
    out = pre(raw_batch(dataset, [i]))
    frame = out["scvla.prompts"][0]
    bins = pose_text.quantize(out["action"][0].numpy())
    assert frame[prompts.FAST]["answer"] == prompts.pose_answer(bins)
    assert pose_text.render_pose_phrase(bins) in frame[prompts.DETECT]["text"]
    assert frame[prompts.DETECT]["answer"] == ["yes"]
    assert frame[prompts.CAUSE]["answer"] is None and prompts.CORRECT not in frame


@pytest.mark.parametrize("cause", ["position", "rotation", "both", "other"])
def test_failure_frames_get_the_families_they_support(small_policy, dataset, cause):
    _, pre, _ = small_policy
    idx = frame_indices(dataset)[cause]
    out = pre(raw_batch(dataset, idx))
    for i, frame in enumerate(out["scvla.prompts"]):
        assert frame[prompts.DETECT]["answer"] == ["no"]
        if cause == "other":
            assert frame[prompts.CAUSE]["answer"] is None and prompts.CORRECT not in frame
            continue
        assert frame[prompts.CAUSE]["answer"] == [cause]
        # The correction quotes the frame's own candidate (its action is that candidate's verified pose).
        k = int(dataset[idx[i]]["candidate_index"])
        cand_bins = pose_text.quantize(out[steps.CANDIDATES_NORMALIZED][i, k].numpy())
        assert pose_text.render_pose_phrase(cand_bins) in frame[prompts.CORRECT]["text"]
        failed_bins = pose_text.quantize(out[steps.ATTEMPT_POSE_NORMALIZED][i].numpy())
        assert frame[prompts.CORRECT]["text"].startswith(
            "The pose where the " + pose_text.render_pose_phrase(failed_bins)
        )
        assert frame[prompts.CORRECT]["answer"] == frame[prompts.FAST]["answer"]


def test_inference_observation_gets_prompts_without_answers(small_policy, dataset):
    _, pre, _ = small_policy
    out = pre(env_observation(dataset, [0, 1], attempt=1))
    assert out.get("action") is None
    for frame in out["scvla.prompts"]:
        assert set(frame) == {prompts.FAST, prompts.DETECT, prompts.CAUSE}
        assert all(v["answer"] is None for v in frame.values())
    assert out[keys.FRONT].shape[-1] == 64


def test_stop_rows_become_the_stop_pose_and_others_are_orthonormal(small_policy):
    _, _, post = small_policy
    action = torch.tensor([[0.1] * 9, [float("nan")] * 9])
    out = post(action)
    assert torch.equal(out[1], torch.zeros(9))
    assert pose_lib.is_stop(out[1].numpy())
    p = out[0].numpy().astype(np.float64)
    assert abs(np.linalg.norm(p[3:6]) - 1) < 1e-5 and abs(p[3:6] @ p[6:9]) < 1e-5


def test_resize_step_only_touches_rgb():
    step = steps.ResizeImagesStep(keys=[keys.FRONT], size=32)
    from lerobot.lerobot_types import TransitionKey

    t = {
        TransitionKey.OBSERVATION: {
            keys.FRONT: torch.rand(2, 3, 64, 64),
            keys.DEPTH: torch.rand(2, 1, 64, 64),
        }
    }
    out = step(t)[TransitionKey.OBSERVATION]
    assert out[keys.FRONT].shape == (2, 3, 32, 32) and out[keys.DEPTH].shape == (2, 1, 64, 64)


def test_nearest_candidate_respects_the_mask():
    action = torch.zeros(1, 9)
    cands = torch.stack([torch.zeros(9), torch.ones(9)])[None]
    idx, ok = steps.nearest_candidate(action, cands, torch.tensor([[0, 1]]))
    assert idx.item() == 1 and ok.item()
    _, ok = steps.nearest_candidate(action, cands, torch.tensor([[0, 0]]))
    assert not ok.item()


def test_processors_save_and_reload_identically(small_policy, dataset, tmp_path):
    from lerobot.policies.factory import make_pre_post_processors

    policy, pre, post = small_policy
    pre.save_pretrained(tmp_path)
    post.save_pretrained(tmp_path)
    pre2, post2 = make_pre_post_processors(policy.config, pretrained_path=str(tmp_path))
    raw = raw_batch(dataset, list(range(6)))
    a, b = pre(dict(raw)), pre2(dict(raw))
    torch.testing.assert_close(a["action"], b["action"])
    assert a["scvla.prompts"] == b["scvla.prompts"]
    x = torch.randn(3, 9)
    torch.testing.assert_close(post(x.clone()), post2(x.clone()))
