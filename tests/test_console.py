"""The main job's console and log file (lerobot_scvla.pipeline.console): no SAPIEN, no training."""

from __future__ import annotations

import ctypes
import json
import logging
import os
import subprocess
import sys
import warnings
from types import SimpleNamespace

import pytest

from lerobot_scvla.pipeline import console
from lerobot_scvla.pipeline.stage import RunContext, default_headline, run_stages, stage, unregister

CHILD = (
    "import sys, warnings\n"
    "print('child stdout line')\n"
    "print('child stderr line', file=sys.stderr)\n"
    "for i in range(3):\n"
    "    print(f'WARNING:lerobot.fake:child warning number {i}', file=sys.stderr)\n"
)


def _noisy_stage(cfg, ctx):
    """A fake stage that makes every kind of output."""
    lib = logging.getLogger("fakelib")
    print("library print line")
    lib.info("library info record")
    for i in range(5):
        lib.warning("disk %d%% full", 90 + i)
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        for i in range(5):
            warnings.warn(f"option {i} is deprecated", FutureWarning, stacklevel=1)
    subprocess.run([sys.executable, "-c", CHILD], check=True)
    os.write(2, b"native fd2 write\n")
    os.write(1, b"native fd1 write\n")
    ctypes.CDLL(None).puts(b"native c stdio puts")  # buffered by C's stdio: flushed by the session
    with console.progress(3, "fake loop", "item") as bar:
        for _ in range(3):
            bar.update()
    return {"answer": 42, "path": "/a/very/long/path/" * 5}


@pytest.fixture
def noisy_stage():
    stage("fake_console", order=999)(_noisy_stage)
    yield "fake_console"
    unregister("fake_console")


def _fd_identity(fd: int) -> tuple[int, int]:
    st = os.fstat(fd)
    return st.st_dev, st.st_ino


def test_session_sends_library_output_to_the_log_only(tmp_path, capfd, noisy_stage):
    log_path = tmp_path / "log.txt"
    before = (_fd_identity(1), _fd_identity(2), sys.stdout, sys.stderr)
    with console.console_session(log_path):
        run_stages(SimpleNamespace(fake_console=None), [noisy_stage], RunContext(tmp_path), log=console.echo)
    assert (_fd_identity(1), _fd_identity(2), sys.stdout, sys.stderr) == before
    out, err = capfd.readouterr()
    shown = out + err
    log = log_path.read_text()
    for text in (
        "library print line", "library info record", "option 3 is deprecated", "disk 93% full",
        "child stdout line", "child stderr line", "native fd2 write", "native fd1 write",
        "native c stdio puts",
    ):  # fmt: skip
        assert text in log, text
    for text in ("library print line", "library info record", "child stdout line", "native fd2 write",
                 "native fd1 write", "native c stdio puts"):  # fmt: skip
        assert text not in shown, text
    # The stage lines (and the figures), the bar, each warning once; all of them in the log too.
    assert "== stage fake_console: A fake stage that makes every kind of output." in out
    assert "== stage fake_console done in" in out and "answer=42" in out and "/a/very/long" not in out
    assert "fake loop" in out and "3/3" in out
    assert out.count("full (fakelib)") == 1 and log.count("full") == 5
    assert out.count("is deprecated") == 1 and log.count("FutureWarning: option") == 5
    assert "FutureWarning: option 0 is deprecated" in out
    assert "== stage fake_console done in" in log


def test_child_output_goes_to_the_log_and_its_warnings_once_to_the_console(tmp_path, capfd):
    from lerobot_scvla.policy.train import stream_command

    log_path = tmp_path / "log.txt"
    with console.console_session(log_path):
        for _ in range(2):  # two runs of the same child: its warnings still once
            rc, text = stream_command([sys.executable, "-c", CHILD], log_file=console.child_output())
            assert rc == 0 and "child warning number 2" in text
    out, _ = capfd.readouterr()
    assert out.count("child warning number") == 1 and "warning: child warning number 0 (lerobot.fake)" in out
    assert "child stdout line" not in out
    assert log_path.read_text().count("child warning number") == 6


def test_exception_restores_everything_and_says_where_the_log_is(tmp_path, capfd):
    log_path = tmp_path / "log.txt"
    before = (_fd_identity(1), _fd_identity(2), sys.stdout, sys.stderr)
    root_handlers = list(logging.getLogger().handlers)
    with pytest.raises(RuntimeError, match="boom") as info, console.console_session(log_path):
        console.echo("== stage fake: starting")
        print("noise before the failure")
        raise RuntimeError("boom: the fake stage broke")
    assert (_fd_identity(1), _fd_identity(2), sys.stdout, sys.stderr) == before
    assert logging.getLogger().handlers == root_handlers and console.active() is None
    assert console.reported(info.value)
    os.write(1, b"fd 1 is the terminal again\n")
    out, err = capfd.readouterr()
    assert "scvla-demo: error: RuntimeError: boom: the fake stage broke" in out
    assert f"full log: {log_path}" in out and "Traceback" not in out + err
    assert "noise before the failure" not in out and "fd 1 is the terminal again" in out
    log = log_path.read_text()
    assert "Traceback (most recent call last)" in log and "noise before the failure" in log


def test_main_exits_non_zero_on_a_failed_stage(tmp_path, capfd, monkeypatch):
    from lerobot_scvla.pipeline import main

    def failing(cfg, ctx):
        """A fake stage that fails."""
        print("output of the failing stage")
        raise ValueError("the fake stage failed\n" + "\n".join(f"detail {i}" for i in range(20)))

    stage("fake_failing", order=998, config_field="doctor")(failing)
    try:
        monkeypatch.setattr(
            sys, "argv", ["scvla-demo", f"--output_dir={tmp_path}", "--stages=[fake_failing]"]
        )
        assert main.main() == 1
    finally:
        unregister("fake_failing")
    out, err = capfd.readouterr()
    assert "== stage fake_failing: A fake stage that fails." in out
    assert "== stage fake_failing failed after" in out
    assert "error: ValueError: the fake stage failed" in out and "detail 19" in out and "detail 3" not in out
    assert f"full log: {tmp_path / 'log.txt'}" in out and "Traceback" not in out + err
    log = (tmp_path / "log.txt").read_text()
    assert "output of the failing stage" in log and "Traceback" in log and "detail 3" in log


def test_verbose_copies_the_log_to_the_console(tmp_path, capfd):
    log_path = tmp_path / "log.txt"
    with console.console_session(log_path, verbose=True):
        console.echo("== stage fake: starting")
        print("library print line")
        os.write(2, b"native fd2 write\n")
        logging.getLogger("fakelib").warning("a warning")
    out, _ = capfd.readouterr()
    log = log_path.read_text()
    for text in ("== stage fake: starting", "library print line", "native fd2 write", "a warning"):
        assert out.count(text) == 1 and text in log, text


def test_helpers_fall_back_outside_a_session(capsys):
    assert console.active() is None and console.child_output() is None
    console.echo("plain line")
    with console.progress(2, "bar") as bar:
        bar.update(2)
    out, err = capsys.readouterr()
    assert out == "plain line\n" and "2/2" in err


def test_child_warning_lines_are_recognized():
    py = console.child_warning("/x/peft/import_utils.py:52: FutureWarning: Support for X < 5.6 is deprecated")
    assert py is not None and py.name == "py.warnings"
    basic = console.child_warning("WARNING:lerobot.utils.import_utils:Could not load libtorchcodec.")
    assert basic is not None and basic.name == "lerobot.utils.import_utils"
    lerobot = console.child_warning("WARNING 2026-12-18 10:42:32 ot_train.py:641 something odd")
    assert lerobot is not None and lerobot.getMessage() == "something odd"
    assert console.child_warning("INFO 2026-12-18 10:42:32 ot_train.py:641 step:1 loss:0.8") is None
    # Numbers and quoted names are the variable parts of a template: these two are one warning.
    job = "WARNING 2026-12-18 10:42:32 figs/eval.py:69 No job name provided, using '{}' as job name."
    first, second = (console.child_warning(job.format(n)) for n in ("scvla_act", "scvla_constant"))
    assert console.message_template(first) == console.message_template(second)


def test_train_progress_and_log_are_streamed(tmp_path):
    from lerobot_scvla.policy.train import run_train

    script = (
        "import sys\n"
        "for step in range(1, 11):\n"
        "    sys.stderr.write(f'\\rTraining: {step * 10}%|##| {step}/10 [00:01<00:01, 1.0step/s]')\n"
        "    sys.stderr.flush()\n"
        "    if step % 5 == 0:\n"
        "        print(f'INFO 2026-01-01 00:00:00 ot_train.py:641 step:{step} loss:{1.0 / step:.3f}')\n"
        "        sys.stdout.flush()\n"
    )
    seen: list[tuple[int, int | None]] = []
    sink = (tmp_path / "child.log").open("w")
    result = run_train(
        [sys.executable, "-c", script, "--steps=10"], tmp_path, check=False, log_file=sink,
        progress=lambda done, total: seen.append((done, total)),
    )  # fmt: skip
    sink.close()
    assert result.returncode == 0 and [m["step"] for m in result.metrics] == [5, 10]
    assert seen[-1] == (10, 10) and [d for d, _ in seen] == sorted(d for d, _ in seen)
    assert "step:10" in (tmp_path / "child.log").read_text() and "step:10" in result.log


def test_stream_command_times_out():
    from lerobot_scvla.policy.train import stream_command

    with pytest.raises(subprocess.TimeoutExpired):
        stream_command([sys.executable, "-c", "import time; print('started', flush=True); time.sleep(30)"],
                       timeout=1.0, poll_interval=0.1)  # fmt: skip


def test_eval_episodes_are_counted_from_the_env_log(tmp_path):
    from lerobot_scvla.eval_runner import EnvFlags, episode_counter

    env_log = tmp_path / "env.jsonl"
    seen: list[tuple[int, int | None]] = []
    poll = episode_counter(
        env_log, EnvFlags(task="Box,Laptop", max_attempts=2), 3, lambda d, t: seen.append((d, t))
    )
    poll()  # no log yet
    records = [
        {"kind": "env", "attempt": 0, "success": True},  # done at its first success
        {"kind": "env", "attempt": 0, "success": False},
        {"kind": "policy", "attempt": 0},
        {"kind": "env", "attempt": 1, "success": False},  # its last attempt
        {"kind": "env", "attempt": 0, "success": False, "stopped": True},
    ]
    text = "".join(json.dumps(r) + "\n" for r in records)
    cut = len("".join(json.dumps(r) + "\n" for r in records[:2])) + 10  # a line cut in the middle
    with env_log.open("a") as f:
        f.write(text[:cut])
    poll()
    assert seen[-1] == (1, 6)
    with env_log.open("a") as f:
        f.write(text[cut:])
    poll()
    assert seen[0] == (0, 6) and seen[-1] == (3, 6)


def test_default_headline_keeps_short_scalars():
    text = default_headline(
        {"n": 3, "rate": 0.123456, "ok": True, "long": "x" * 80, "d": {"a": 1}, "seconds": 2}
    )
    assert text == "n=3, rate=0.1235, ok=True"
