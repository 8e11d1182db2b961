"""The viewer's geometry, a rollout without a render device, and the scvla-viz command line (no Vulkan)."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from lerobot_scvla.pose import camera_to_world, orthonormalize, project_point
from lerobot_scvla.rollout_log import EnvAttemptRecord, PolicyAttemptRecord, append_record
from lerobot_scvla.scenes import SceneKey
from lerobot_scvla.viz import paths
from lerobot_scvla.viz.geometry import (
    ARROW_LENGTH,
    cam_points_to_world,
    depth_to_points,
    image_arrows,
    world_arrows,
    world_points_to_cam,
)

from ..conftest import venv_command
from .rrd import Rrd

K = np.array([[40.0, 0.0, 16.0], [0.0, 40.0, 16.0], [0.0, 0.0, 1.0]])


def test_depth_back_projects_through_pixel_centres():
    depth = np.full((32, 32), 2.0)
    depth[0, 0] = 0.0
    pts, valid = depth_to_points(depth[..., None], K)
    assert not valid[0, 0] and valid.sum() == 32 * 32 - 1
    np.testing.assert_allclose(project_point(pts[5, 7], K), [7.5, 5.5])
    np.testing.assert_allclose(pts[..., 2][valid], 2.0)


def test_world_and_camera_frames_round_trip():
    rng = np.random.default_rng(0)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    ext = np.concatenate([q * np.sign(np.linalg.det(q)), rng.normal(size=(3, 1))], axis=1)
    p = rng.normal(size=(5, 3))
    np.testing.assert_allclose(world_points_to_cam(cam_points_to_world(p, ext), ext), p, atol=1e-12)
    pose = np.r_[0.1, 0.2, 3.0, 0.0, 0.0, 2.0, 1.0, 1.0, 0.0]
    arr = world_arrows(pose, ext)
    want = camera_to_world(orthonormalize(pose), ext)
    np.testing.assert_allclose(arr.point, want[:3])
    np.testing.assert_allclose(np.linalg.norm(arr.up), ARROW_LENGTH)
    np.testing.assert_allclose(arr.forward / ARROW_LENGTH, want[6:9])


def test_image_arrows_skip_poses_behind_the_camera():
    ahead = image_arrows(np.r_[0.0, 0.0, 2.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0], K)
    assert ahead.in_front
    np.testing.assert_allclose(ahead.point, [16.0, 16.0])
    np.testing.assert_allclose(ahead.forward, [40.0 * 0.3 / 2.0, 0.0])
    assert not image_arrows(np.r_[0.0, 0.0, -1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0], K).in_front
    toward = image_arrows(np.r_[0.1, 0.0, 0.2, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0], K)  # tip clamped in front
    assert toward.in_front and np.all(np.isfinite(toward.up))


@pytest.fixture
def geometry_log(tmp_path):
    """A hand-written env log (an oracle success after a pose off the part) and a policy log."""
    from lerobot_scvla.sim.labels import label_pose
    from lerobot_scvla.sim.oracle import oracle_pose
    from lerobot_scvla.sim.spec import make_scene_spec

    spec = make_scene_spec(SceneKey("Microwave", "test", 3, 5), 32)
    good = oracle_pose(spec)
    bad = good.copy()
    bad[0] += 0.8
    env_log, policy_log = tmp_path / "env.jsonl", tmp_path / "policy.jsonl"
    for k, pose in enumerate((bad, good)):
        label = label_pose(spec, pose)
        ok = bool(label.expected_success)
        rec = EnvAttemptRecord(
            5, k, "Microwave", "test", 3, list(pose), ok, label.cause(ok).word, 0.3 * ok, task=spec.task
        )
        append_record(env_log, rec)
        append_record(policy_log, PolicyAttemptRecord(5, k, "fast" if k == 0 else "slow", pose=list(pose)))
    # another category with the same scene index: ambiguous without --category
    append_record(env_log, EnvAttemptRecord(5, 0, "Box", "test", 3, list(bad), False, "position", 0.0))
    return env_log, policy_log, spec, bad, good


def test_rollout_without_a_render_device(geometry_log, tmp_path):
    from lerobot_scvla.sim.labels import affordance_mask
    from lerobot_scvla.viz import save_episode_recording
    from lerobot_scvla.viz.log_rollout import RolloutLogError, rollout_view

    env_log, policy_log, spec, bad, good = geometry_log
    with pytest.raises(RolloutLogError, match="several categories"):
        rollout_view(env_log, None, 5, render=False, image_size=32)
    view = rollout_view(env_log, policy_log, 5, category="Microwave", render=False, image_size=32)
    assert [a.system for a in view.attempts] == ["fast", "slow"]
    assert view.camera.front is None and (view.camera.depth > 0).sum() > 20
    np.testing.assert_array_equal(view.affordance, affordance_mask(spec))
    assert any("policy records carry no category" in n for n in view.notes)
    out = save_episode_recording(
        env_log, policy_log, 5, tmp_path / "g.rrd", category="Microwave", render=False, image_size=32
    )
    rrd = Rrd(out)
    want = camera_to_world(orthonormalize(good), spec.camera.extrinsics)
    origin = rrd[paths.pose_3d("attempt_1") + "/up", "Arrows3D:origins"].array(paths.ATTEMPT_TIMELINE, 1)
    np.testing.assert_allclose(origin, [want[:3]], atol=1e-5)
    assert not rrd.has(paths.FRONT, "Image:buffer") and rrd.has(paths.DEPTH, "DepthImage:buffer")
    with pytest.raises(RolloutLogError, match="no env record"):
        rollout_view(env_log, None, 99, render=False)


def test_episodes_of_a_log_and_the_one_picked(geometry_log):
    from lerobot_scvla.viz.log_rollout import list_episodes, pick_episode

    env_log, *_ = geometry_log
    episodes = list_episodes(env_log)
    assert [(e.category, e.scene_index, e.attempts, e.success) for e in episodes] == [
        ("Box", 5, 1, False),
        ("Microwave", 5, 2, True),
    ]
    assert episodes[0].causes == ("position",)
    assert pick_episode(env_log) == episodes[1] and episodes[1].corrected


def test_cli_saves_a_recording_and_a_png(geometry_log, tmp_path, capsys):
    from lerobot_scvla.viz.cli import main

    env_log, policy_log, *_ = geometry_log
    rrd, png = tmp_path / "cli.rrd", tmp_path / "cli.png"
    argv = ["--rollout-log", str(env_log), "--policy_log", str(policy_log), "--scene_index", "5"]
    argv += ["--category", "Microwave", "--image_size", "32", "--no_render", "--mode", "save"]
    assert main([*argv, "--output", str(rrd), "--png", str(png)]) == 0
    assert rrd.is_file() and png.is_file() and png.stat().st_size > 10_000
    assert f"Open it with: rerun {rrd}" in capsys.readouterr().out
    assert main(["--rollout_log", str(env_log), "--scene_index", "5", "--no_render", "--mode", "save"]) == 2
    picked = tmp_path / "picked.rrd"  # no --scene_index: a corrected episode is picked
    assert (
        main(["--rollout_log", str(env_log), "--no_render", "--mode", "save", "--output", str(picked)]) == 0
    )
    assert "showing Microwave scene 5 (2 attempt(s), success)" in capsys.readouterr().out and picked.is_file()
    with pytest.raises(SystemExit):
        main(["--mode", "save"])  # neither a dataset nor a rollout log


def test_console_script_is_installed():
    out = subprocess.run([venv_command("scvla-viz"), "--help"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and "--rollout_log" in out.stdout and "spawn" in out.stdout


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.timeout(120)  # serve_grpc(default_blueprint=...) deadlocked in rerun-sdk 0.33.1; we avoid it
def test_serve_mode_serves_grpc_and_a_web_viewer():
    import socket
    import urllib.request

    import rerun as rr

    from lerobot_scvla.viz.blueprint import scvla_blueprint
    from lerobot_scvla.viz.recording import close_recording, open_recording

    grpc_port, web_port = _free_port(), _free_port()
    rec = open_recording("serve test", "serve", scvla_blueprint(), grpc_port=grpc_port, web_port=web_port)
    rec.log(f"{paths.CURVES}/displacement", rr.Scalars([0.2]))
    close_recording(rec, "serve", block=False)
    assert urllib.request.urlopen(f"http://127.0.0.1:{web_port}", timeout=10).status == 200
    socket.create_connection(("127.0.0.1", grpc_port), timeout=5).close()
    with pytest.raises(ValueError, match="output"):
        open_recording("x", "save", scvla_blueprint())


def test_a_stop_action_ends_the_timeline_without_arrows(tmp_path):
    from lerobot_scvla.sim.oracle import oracle_pose
    from lerobot_scvla.sim.spec import make_scene_spec
    from lerobot_scvla.viz import save_episode_recording

    spec = make_scene_spec(SceneKey("Box", "test", 0, 2), 32)
    bad = oracle_pose(spec).copy()
    bad[0] += 0.8
    env_log, policy_log = tmp_path / "env.jsonl", tmp_path / "policy.jsonl"
    append_record(env_log, EnvAttemptRecord(2, 0, "Box", "test", 0, list(bad), False, "position", 0.0))
    append_record(env_log, EnvAttemptRecord(2, 1, "Box", "test", 0, [0.0] * 9, False, "none", 0.0, True))
    append_record(
        policy_log, PolicyAttemptRecord(2, 1, "stop", {"detect": "Is the box open?"}, {"detect": "yes"})
    )
    rrd = Rrd(
        save_episode_recording(env_log, policy_log, 2, tmp_path / "stop.rrd", render=False, image_size=32)
    )
    assert rrd.has(paths.pose_3d("attempt_0") + "/up", "Arrows3D:origins")
    assert not any(e.startswith("/" + paths.pose_3d("attempt_1")) for e in rrd.entities)
    doc = rrd[paths.ATTEMPT_TEXT, "TextDocument:text"].at(paths.ATTEMPT_TIMELINE, 1)[0]
    assert "stop system — stopped" in doc and "→ `yes`" in doc


def test_png_text_panel_stops_before_the_legend():
    from lerobot_scvla.viz.summary_png import panel_rows

    assert panel_rows(["a", "b\nc"], limit=3) == ["a", "b", "c"]
    rows = panel_rows([f"line {i}\n  wrapped" for i in range(20)], limit=10)
    assert len(rows) == 10 and rows[-1] == "... 31 more lines in the recording"
