"""The cause prompt's surface fact (``--policy.ablations.cause_surface``): fit, bins, processor, slow."""

import numpy as np
import pytest

from lerobot_scvla import keys
from lerobot_scvla import pose as pose_lib
from lerobot_scvla.experts.geometric import RepeatExpert
from lerobot_scvla.policy import contact_surface
from lerobot_scvla.policy import processor_steps as steps
from lerobot_scvla.policy.decoding import DecodeResult
from lerobot_scvla.policy.slow_observation import observation_from_batch
from lerobot_scvla.policy.slow_system import ModelSlowSystem, SlowSettings
from lerobot_scvla.policy.text import pose_text, prompts
from lerobot_scvla.schema import FailureCause
from lerobot_scvla.testing import failed_pose, make_scene
from tests.policy.conftest import frame_indices, make_small_policy, raw_batch


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_fit_is_the_approach_square_to_the_plane_whatever_the_executed_rotation(seed):
    rng = np.random.default_rng(seed)
    scene = make_scene(rng, 64)
    tilted = failed_pose(rng, scene, FailureCause.ROTATION)
    assert pose_lib.rotation_error_deg(tilted, scene.normal) > 30
    up = contact_surface.contact_surface_up(scene.depth, scene.intrinsics, tilted)
    assert up is not None and abs(np.linalg.norm(up) - 1) < 1e-9
    assert pose_lib.angle_deg(up, -scene.normal) < 1.0


def test_no_depth_return_is_no_fit():
    scene = make_scene(np.random.default_rng(3), 32)
    assert (
        contact_surface.contact_surface_up(np.zeros_like(scene.depth), scene.intrinsics, scene.pose) is None
    )
    assert contact_surface.surface_up_bins(None, np.ones(9), np.zeros(9)) is None


def test_an_approach_square_to_the_surface_reads_as_its_own_up_bins():
    rng = np.random.default_rng(5)
    scene = make_scene(rng, 64)
    scale, offset = rng.uniform(0.5, 2.0, 9), rng.uniform(-0.3, 0.3, 9)
    up = contact_surface.contact_surface_up(scene.depth, scene.intrinsics, scene.pose)
    bins = contact_surface.surface_up_bins(up, scale, offset)
    pose_bins = pose_text.quantize(scene.pose * scale + offset)
    assert np.abs(np.asarray(bins) - pose_bins[pose_lib.UP]).max() <= 1  # the fit is within a bin of it


def test_the_cause_prompt_quotes_the_surface_only_when_asked():
    bins = list(range(9))
    paper = prompts.render_cause_prompt("open the drawer", bins)
    assert "surface" not in paper
    quoted = prompts.render_cause_prompt("open the drawer", bins, surface_bins=[3, -4, 50])
    sentence = "The surface at the contact point faces the up 3D direction [3, -4, 50]."
    assert quoted == paper.replace(" It did not", f" {sentence} It did not", 1)
    assert prompts.NO_SURFACE_SENTENCE in prompts.render_cause_prompt(
        "open the drawer", bins, surface_bins=None
    )
    with pytest.raises(ValueError, match="3 bins"):
        prompts.surface_sentence([1, 2])


def test_the_surface_words_are_single_tokens_of_the_default_vocabulary():
    from lerobot_scvla.policy.tokenizer import WordTokenizer

    tok = WordTokenizer.default()
    for word in (" surface", " faces", " seen"):
        assert len(tok.encode(word)) == 1


class AskedTexts:
    """A prompt model that records what it is asked and answers "rotation"."""

    def __init__(self):
        self.texts: list[str] = []

    def ask(self, family, text, images, temperature=0.0):
        self.texts.append(text)
        return DecodeResult(
            text="rotation", values=["rotation"], ids=[], generated_tokens=0, forward_passes=0, logprob=0.0
        )


@pytest.fixture(scope="module")
def surface_policy(dataset):
    return make_small_policy(dataset, ablations={"cause_surface": True})


def test_training_and_the_slow_system_read_the_same_surface_fact(surface_policy, dataset):
    policy, pre, _ = surface_policy
    idx = frame_indices(dataset)["rotation"] + frame_indices(dataset)["both"]
    out = pre(raw_batch(dataset, idx))
    asked = AskedTexts()
    slow = ModelSlowSystem(asked, RepeatExpert(), SlowSettings.from_config(policy.config))
    assert slow.settings.cause_surface
    for i, frame in enumerate(out[steps.PROMPTS]):
        text = frame[prompts.CAUSE]["text"]
        assert "The surface at the contact point faces" in text
        obs = observation_from_batch(policy.config, out, i)
        assert slow.cause(obs, obs.executed_pose) is FailureCause.ROTATION
        assert asked.texts[-1] == text  # the slow system asks what training rendered
    step = next(s for s in pre.steps if isinstance(s, steps.PromptStep))
    assert step.get_config()["cause_surface"] is True


def test_the_surface_fact_without_depth_names_the_missing_key(surface_policy, dataset):
    _, pre, _ = surface_policy
    batch = raw_batch(dataset, frame_indices(dataset)["rotation"][:1])
    del batch[keys.DEPTH]
    with pytest.raises(ValueError, match=r"cause_surface.*observation\.images\.depth"):
        pre(batch)


def test_the_default_cause_prompt_is_the_papers(small_policy, dataset):
    _, pre, _ = small_policy
    out = pre(raw_batch(dataset, frame_indices(dataset)["rotation"][:2]))
    assert all("surface" not in f[prompts.CAUSE]["text"] for f in out[steps.PROMPTS])
