import numpy as np
import pytest

from lerobot_scvla import pose as pose_lib
from lerobot_scvla.camera import normal_map
from lerobot_scvla.experts.geometric import DepthSurfaceExpert, RepeatExpert, point_map
from lerobot_scvla.policy.slow_system import (
    EpisodeState,
    OracleGatedSlowSystem,
    PoseNormalizer,
    SelfCorrection,
    SlowObservation,
    SlowSettings,
)
from lerobot_scvla.schema import FailureCause
from lerobot_scvla.testing import failed_pose, make_scene


def _obs(scene, executed, oracle_success=None, oracle_cause=None):
    return SlowObservation(
        task=scene.task,
        images={},
        executed_pose=executed,
        normalizer=PoseNormalizer(np.full(9, 0.5), np.zeros(9)),
        depth=scene.depth.astype(np.float64),
        intrinsics=scene.intrinsics,
        oracle_success=oracle_success,
        oracle_cause=oracle_cause,
    )


class Scripted(SelfCorrection):
    def __init__(self, done_after: int, max_corrections: int = 3):
        super().__init__(SlowSettings(max_corrections=max_corrections))
        self.calls: list[str] = []
        self.done_after = done_after

    def detect(self, obs, executed_pose):
        self.calls.append("detect")
        return self.calls.count("detect") > self.done_after

    def cause(self, obs, executed_pose):
        self.calls.append("cause")
        return FailureCause.BOTH

    def experts(self, cause, obs, failed_pose, n):
        self.calls.append("experts")
        return RepeatExpert().propose(cause, obs, failed_pose, n)

    def correct(self, obs, failed_pose, cause, candidate):
        self.calls.append("correct")
        return np.zeros(9)


def test_self_correction_asks_cause_and_experts_once_then_corrects():
    scene = make_scene(np.random.default_rng(0), 32)
    system, state = Scripted(done_after=2), EpisodeState()
    obs = _obs(scene, scene.pose)
    assert system.step(obs, state).pose is not None
    assert system.step(obs, state).pose is not None
    decision = system.step(obs, state)
    assert decision.pose is None and decision.reason == "detected success"
    assert system.calls == ["detect", "cause", "experts", "correct", "detect", "correct", "detect"]


def test_self_correction_stops_after_max_corrections():
    scene = make_scene(np.random.default_rng(1), 32)
    system, state = Scripted(done_after=99, max_corrections=1), EpisodeState()
    obs = _obs(scene, scene.pose)
    assert system.step(obs, state).pose is not None
    assert system.step(obs, state).reason == "out of corrections"
    assert Scripted(99, max_corrections=0).step(obs, EpisodeState()).pose is None


def test_depth_normals_match_the_plane():
    scene = make_scene(np.random.default_rng(2), 48)
    normals = normal_map(point_map(scene.depth, scene.intrinsics))
    cos = normals[5:-5, 5:-5] @ scene.normal
    assert cos.min() > 0.999


@pytest.mark.parametrize("cause", [FailureCause.POSITION, FailureCause.ROTATION, FailureCause.BOTH])
def test_depth_expert_candidates_lie_on_the_surface(cause):
    rng = np.random.default_rng(3)
    scene = make_scene(rng, 64)
    bad = failed_pose(rng, scene, cause)
    fb = DepthSurfaceExpert(radius=0.06).propose(cause, _obs(scene, bad), bad, 4)
    assert len(fb) == 4 and fb.calls and np.all(np.diff(fb.scores) <= 1e-12)
    for cand in fb.poses:
        up_err = pose_lib.rotation_error_deg(cand, scene.normal)
        if cause in (FailureCause.ROTATION, FailureCause.BOTH):
            assert up_err < 2.0  # up = -normal: no rotation error any more
        else:
            np.testing.assert_allclose(cand[3:6], pose_lib.orthonormalize(bad)[3:6], atol=1e-9)
        assert abs(np.linalg.norm(cand[3:6]) - 1) < 1e-9
        if cause is FailureCause.POSITION:
            assert np.linalg.norm(cand[:3] - bad[:3]) > 0  # position candidates move the point
    if cause is FailureCause.ROTATION:
        assert np.linalg.norm(fb.poses[0][:3] - bad[:3]) < 0.2  # the point stays near the failed one


def test_depth_expert_without_depth_repeats_the_failed_pose():
    scene = make_scene(np.random.default_rng(4), 32)
    obs = _obs(scene, scene.pose)
    obs.depth = None
    fb = DepthSurfaceExpert().propose(FailureCause.POSITION, obs, scene.pose, 2)
    np.testing.assert_allclose(fb.poses, np.stack([scene.pose] * 2))


def test_oracle_gated_uses_labels_when_present():
    class NoModel:
        def ask(self, *a, **k):
            raise AssertionError("the model must not be asked")

    system = OracleGatedSlowSystem(NoModel(), RepeatExpert())
    scene = make_scene(np.random.default_rng(5), 32)
    obs = _obs(scene, scene.pose, oracle_success=False, oracle_cause=FailureCause.ROTATION)
    assert system.detect(obs, scene.pose) is False
    assert system.cause(obs, scene.pose) is FailureCause.ROTATION


def test_pose_normalizer_round_trip():
    norm = PoseNormalizer(np.linspace(0.5, 2, 9), np.linspace(-1, 1, 9))
    x = np.random.default_rng(0).normal(size=9)
    np.testing.assert_allclose(norm.unnormalize(norm.normalize(x)), x)


class _Answers:
    """A prompt model that answers every prompt with a fixed answer and probability."""

    def __init__(self, answer: str, probability: float):
        self.answer, self.probability = answer, probability

    def ask(self, family, text, images, temperature=0.0):
        from lerobot_scvla.policy.decoding import DecodeResult

        return DecodeResult(self.answer, [self.answer], [], 1, 1, float(np.log(self.probability)))


def _imaged_obs(seed: int = 6):
    import torch

    scene = make_scene(np.random.default_rng(seed), 32)
    obs = _obs(scene, scene.pose)
    obs.images = {"front": torch.zeros(3, 8, 8), "end_state": torch.zeros(3, 8, 8)}
    return scene, obs


@pytest.mark.parametrize(
    ("answer", "probability", "threshold", "done", "p_yes"),
    [
        ("yes", 0.7, 0.5, True, 0.7),
        ("yes", 0.7, 0.8, False, 0.7),
        ("no", 0.9, 0.5, False, 0.1),
        ("no", 0.6, 0.3, True, 0.4),
    ],
)
def test_detection_stops_only_above_the_threshold(answer, probability, threshold, done, p_yes):
    from lerobot_scvla.policy.slow_system import DETECT_SCORE, ModelSlowSystem

    system = ModelSlowSystem(
        _Answers(answer, probability), RepeatExpert(), SlowSettings(detect_threshold=threshold)
    )
    scene, obs = _imaged_obs()
    system.begin()
    assert system.detect(obs, scene.pose) is done
    assert system.trace.scores[DETECT_SCORE] == pytest.approx(p_yes)


class _CauseRecorder(RepeatExpert):
    def __init__(self):
        self.asked: list[FailureCause] = []

    def propose(self, cause, obs, failed_pose, n):
        self.asked.append(cause)
        return super().propose(cause, obs, failed_pose, n)


@pytest.mark.parametrize(
    ("selection", "asked"), [("adaptive", FailureCause.ROTATION), ("both", FailureCause.BOTH)]
)
def test_expert_selection_both_asks_every_expert(selection, asked):
    from lerobot_scvla.policy.slow_system import ModelSlowSystem

    expert = _CauseRecorder()
    system = ModelSlowSystem(_Answers("no", 0.9), expert, SlowSettings(expert_selection=selection))
    scene, obs = _imaged_obs()
    system.experts(FailureCause.ROTATION, obs, scene.pose, 2)
    assert expert.asked == [asked]


def test_fast_then_experts_sends_candidates_without_asking_the_model():
    from lerobot_scvla.policy.slow_system import FastThenExpertsSlowSystem

    expert = _CauseRecorder()
    system = FastThenExpertsSlowSystem(expert, SlowSettings(max_corrections=2))
    scene, obs = _imaged_obs()
    state = EpisodeState()
    system.begin()
    first = system.step(obs, state)
    assert first.reason == "candidate 1" and first.pose is not None
    np.testing.assert_allclose(first.pose, obs.normalizer.normalize(scene.pose))  # RepeatExpert's candidate
    assert expert.asked == [FailureCause.BOTH] and len(system.trace.expert_calls) == 1
    system.begin()
    assert system.step(obs, state).reason == "candidate 2" and not system.trace.expert_calls  # asked once
    assert system.step(obs, state).pose is None and state.stopped


def test_make_slow_system_builds_each_name_with_the_config_settings():
    from lerobot_scvla.experts.geometric import RepeatExpert
    from lerobot_scvla.policy.configuration_blocks import SLOW_SYSTEMS, AblationsConfig, SlowSystemConfig
    from lerobot_scvla.policy.configuration_scvla import SCVLAConfig
    from lerobot_scvla.policy.slow_system import make_slow_system

    for name in SLOW_SYSTEMS:
        cfg = SCVLAConfig(
            device="cpu",
            slow=SlowSystemConfig(max_corrections=2),
            ablations=AblationsConfig(slow_system=name),
        )
        system = make_slow_system(cfg, _Answers("no", 0.9), RepeatExpert())
        assert system.settings.max_corrections == 2, name
    assert make_slow_system(cfg, _Answers("no", 0.9), RepeatExpert()).name == "fast_then_experts"
