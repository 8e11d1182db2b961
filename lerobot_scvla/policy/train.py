"""Training the SC-VLA policy with LeRobot's own train loop (``lerobot-train`` in a subprocess).

:func:`train_tiny` is the entry point the main job's training stage calls; it returns the checkpoint and the
metrics LeRobot logged. A subprocess keeps LeRobot's CLI semantics exactly (plugin discovery, draccus
parsing, ``TrainPipelineConfig`` validation) and isolates its global state (logging, seeds, accelerate).
"""

from __future__ import annotations

import codecs
import os
import re
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

from lerobot_scvla.video_decoding import video_backend

LAST_CHECKPOINT = Path("checkpoints") / "last" / "pretrained_model"
_METRIC_RE = re.compile(r"([A-Za-z_/]+):(-?[0-9.]+(?:e[-+]?[0-9]+)?)([KMBT]?)")
_SUFFIX = {"": 1.0, "K": 1e3, "M": 1e6, "B": 1e9, "T": 1e12}
_TQDM_STEP_RE = re.compile(r"Training:\s*\d+%\|[^|]*\|\s*(\d+)/(\d+)")

ProgressFn = Callable[[int, int | None], None]
"""A progress callback: ``(done, total)`` (``total`` may be ``None`` when unknown)."""


def lerobot_executable(name: str, install_hint: str) -> str:
    """Console script ``name`` beside this Python (the venv's ``bin``), else on ``PATH``.

    Raises:
        FileNotFoundError: if it is not installed (the message names ``install_hint``).
    """
    candidate = Path(sys.executable).parent / name
    if candidate.exists():
        return str(candidate)
    found = shutil.which(name)
    if not found:
        raise FileNotFoundError(f"{name} is not installed ({install_hint}).")
    return found


def lerobot_train_executable() -> str:
    """``lerobot-train`` (see :func:`lerobot_executable`)."""
    return lerobot_executable("lerobot-train", "pip install 'lerobot[training]'")


def parse_train_log(text: str) -> list[dict[str, float]]:
    """The metric lines LeRobot's train loop logs (``step:25 smpl:200 ... loss:4.123 ... smp/s:38``)."""
    rows = []
    for line in text.splitlines():
        start = line.find("step:")
        if start < 0 or " loss:" not in line:
            continue
        row = {}
        for name, value, suffix in _METRIC_RE.findall(line[start:]):
            row[name] = float(value) * _SUFFIX[suffix]
        if "step" in row and "loss" in row:
            rows.append(row)
    return rows


@dataclass
class TrainResult:
    """What one ``lerobot-train`` run produced.

    Attributes:
        command: the command line.
        output_dir: LeRobot's output folder.
        returncode: the process's exit status.
        metrics: the logged metric lines (:func:`parse_train_log`).
        log: the combined stdout / stderr.
    """

    command: list[str]
    output_dir: Path
    returncode: int
    metrics: list[dict[str, float]] = field(default_factory=list)
    log: str = ""

    @property
    def checkpoint(self) -> Path:
        """The last checkpoint's ``pretrained_model`` folder (``--policy.path`` / ``from_pretrained``)."""
        return self.output_dir / LAST_CHECKPOINT

    @property
    def first_loss(self) -> float:
        """The first logged loss (an average over the first ``log_freq`` steps)."""
        return self.metrics[0]["loss"]

    @property
    def last_loss(self) -> float:
        """The last logged loss."""
        return self.metrics[-1]["loss"]

    def check(self) -> TrainResult:
        """Raises ``RuntimeError`` with the log's tail unless the run succeeded and wrote a checkpoint."""
        if self.returncode != 0 or not (self.checkpoint / "model.safetensors").is_file():
            raise RuntimeError(
                f"lerobot-train failed (exit {self.returncode}): {' '.join(self.command)}\n{self.log[-4000:]}"
            )
        return self


def train_command(
    dataset_root: str | Path,
    repo_id: str,
    output_dir: str | Path,
    steps: int,
    batch_size: int = 8,
    policy_path: str | Path | None = None,
    policy_type: str = "scvla",
    device: str = "cpu",
    log_freq: int | None = None,
    save_freq: int | None = None,
    num_workers: int = 0,
    extra_args: Sequence[str] = (),
) -> list[str]:
    """The ``lerobot-train`` command line for an SC-VLA dataset on disk (offline: no Hub, no wandb).

    Args:
        dataset_root: the LeRobotDataset folder.
        repo_id: its repo id.
        output_dir: LeRobot's output folder (must not exist).
        steps: optimizer steps.
        batch_size: frames per step.
        policy_path: fine-tune this checkpoint (``--policy.path``) instead of a fresh ``policy_type``.
        policy_type: the fresh policy's type (``scvla``; ``act`` for the baseline, with its own flags in
            ``extra_args``).
        device: ``cpu`` or ``cuda``.
        log_freq: metric lines every this many steps (default: steps // 10, at least 1).
        save_freq: checkpoint every this many steps (default: only at the end).
        num_workers: data-loader workers.
        extra_args: more ``--key=value`` flags (e.g. ``--policy.adapters.ema_decay=0.999``).
    """
    policy_flag = (
        f"--policy.path={policy_path}" if policy_path is not None else f"--policy.type={policy_type}"
    )
    return [
        lerobot_train_executable(),
        policy_flag,
        f"--dataset.repo_id={repo_id}",
        f"--dataset.root={dataset_root}",
        "--dataset.depth_output_unit=m",
        f"--dataset.video_backend={video_backend()}",
        "--policy.push_to_hub=false",
        f"--policy.device={device}",
        f"--output_dir={output_dir}",
        f"--steps={steps}",
        f"--batch_size={batch_size}",
        f"--num_workers={num_workers}",
        f"--log_freq={log_freq or max(1, steps // 10)}",
        f"--save_freq={save_freq or steps}",
        "--wandb.enable=false",
        *extra_args,
    ]


def offline_env(base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment for an offline run: no Hub, no wandb."""
    env = dict(os.environ if base is None else base)
    env.setdefault("HF_HUB_OFFLINE", "1")
    env.setdefault("HF_DATASETS_OFFLINE", "1")
    env.setdefault("WANDB_MODE", "disabled")
    return env


def train_tiny(
    dataset_root: str | Path,
    repo_id: str,
    output_dir: str | Path,
    steps: int = 300,
    batch_size: int = 8,
    policy_path: str | Path | None = None,
    extra_args: Sequence[str] = (),
    device: str = "cpu",
    timeout: float | None = None,
    check: bool = True,
    *,
    log_file: TextIO | None = None,
    progress: ProgressFn | None = None,
) -> TrainResult:
    """Trains SC-VLA (the default tiny backbone unless ``extra_args`` say otherwise) with ``lerobot-train``.

    Args:
        dataset_root: the dataset folder (built by the SC-VLA dataset builders).
        repo_id: its repo id.
        output_dir: LeRobot's output folder (must not exist).
        steps: optimizer steps (300 steps at batch 8 take a few minutes on 2 CPU cores).
        batch_size: frames per step.
        policy_path: continue from this checkpoint (``--policy.path``), e.g. for CPL rounds.
        extra_args: more flags, e.g. ``["--policy.adapters.finetune_mode=adapters",
            "--policy.adapters.ema_decay=0.999"]``.
        device: ``cpu`` or ``cuda``.
        timeout: seconds before the run is killed.
        check: raise if the run fails.
        log_file: stream the run's output there as it arrives (see :func:`run_train`).
        progress: called with ``(step, steps)`` as the run advances (see :func:`run_train`).

    Returns:
        The run's :class:`TrainResult` (``.checkpoint`` is the ``pretrained_model`` folder).
    """
    cmd = train_command(
        dataset_root, repo_id, output_dir, steps, batch_size, policy_path=policy_path, device=device,
        extra_args=extra_args,
    )  # fmt: skip
    return run_train(cmd, output_dir, timeout=timeout, check=check, log_file=log_file, progress=progress)


def run_train(
    cmd: Sequence[str],
    output_dir: str | Path,
    timeout: float | None = None,
    check: bool = True,
    *,
    log_file: TextIO | None = None,
    progress: ProgressFn | None = None,
) -> TrainResult:
    """Runs a ``lerobot-train`` command line offline and parses its log (any policy type or config).

    Without ``log_file`` and ``progress`` the output is captured (stdout, then stderr); with either, it is
    read as it arrives (stdout and stderr interleaved), copied to ``log_file`` and scanned for the step.

    Args:
        cmd: the command (:func:`train_command`, or one with ``--config_path``).
        output_dir: its ``--output_dir``.
        timeout: seconds before the run is killed.
        check: raise if the run fails.
        log_file: a text stream that gets the output as it arrives (e.g. the main job's log).
        progress: called with ``(step, steps)`` whenever LeRobot reports a step (its ``Training`` bar or
            a metric line, :func:`parse_train_log`); ``steps`` is the command's ``--steps`` (or ``None``).
    """
    cmd = list(cmd)
    if log_file is None and progress is None:
        proc = subprocess.run(
            cmd, capture_output=True, text=True, env=offline_env(), timeout=timeout, check=False
        )
        returncode, log = proc.returncode, proc.stdout + proc.stderr
    else:
        on_text = _train_progress(progress, _flag_int(cmd, "--steps")) if progress is not None else None
        returncode, log = stream_command(cmd, offline_env(), timeout, log_file, on_text=on_text)
    result = TrainResult(cmd, Path(output_dir), returncode, parse_train_log(log), log)
    return result.check() if check else result


def _flag_int(cmd: Sequence[str], flag: str) -> int | None:
    """The integer value of ``--flag=N`` in a command line (the last one), or ``None``."""
    value = None
    for arg in cmd:
        if arg.startswith(flag + "="):
            try:
                value = int(arg.split("=", 1)[1])
            except ValueError:
                value = None
    return value


def _train_progress(progress: ProgressFn, steps: int | None) -> Callable[[str], None]:
    """A text callback that finds LeRobot's step in ``lerobot-train`` output and reports it."""
    state = {"partial": "", "step": 0}

    def on_text(text: str) -> None:
        pieces = re.split(r"[\r\n]", state["partial"] + text)
        state["partial"] = pieces.pop()
        step = state["step"]
        for piece in pieces:
            for done, _total in _TQDM_STEP_RE.findall(piece):
                step = max(step, int(done))
            for row in parse_train_log(piece):
                step = max(step, int(row["step"]))
        if step > state["step"]:
            state["step"] = step
            progress(step, steps)

    return on_text


def stream_command(
    cmd: Sequence[str],
    env: Mapping[str, str] | None = None,
    timeout: float | None = None,
    log_file: TextIO | None = None,
    on_text: Callable[[str], None] | None = None,
    poll: Callable[[], None] | None = None,
    poll_interval: float = 0.5,
) -> tuple[int, str]:
    """Runs ``cmd`` with stdout and stderr merged, reading its output as it arrives.

    Args:
        cmd: the command line.
        env: its environment (default: this process's).
        timeout: seconds before it is killed (``subprocess.TimeoutExpired`` is raised, as by ``run``).
        log_file: a text stream that gets every piece of output as it arrives.
        on_text: called with every piece of output (from a reader thread).
        poll: called every ``poll_interval`` seconds while the command runs, and once at its end.
        poll_interval: seconds between ``poll`` calls.

    Returns:
        ``(exit status, the whole output)``.
    """
    cmd = list(cmd)
    proc = subprocess.Popen(
        cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        env=None if env is None else dict(env),
    )  # fmt: skip
    assert proc.stdout is not None
    pipe = proc.stdout
    chunks: list[str] = []

    def pump() -> None:
        decoder = codecs.getincrementaldecoder("utf-8")(errors="replace")
        while True:
            data = pipe.read1(65536)
            text = decoder.decode(data, final=not data)
            if text:
                chunks.append(text)
                if log_file is not None:
                    log_file.write(text)
                    log_file.flush()
                if on_text is not None:
                    on_text(text)
            if not data:
                return

    reader = threading.Thread(target=pump, name="stream-command", daemon=True)
    reader.start()
    deadline = None if timeout is None else time.monotonic() + timeout
    try:
        while True:
            try:
                proc.wait(timeout=poll_interval)
                break
            except subprocess.TimeoutExpired:
                if poll is not None:
                    poll()
                if deadline is not None and time.monotonic() > deadline:
                    proc.kill()
                    proc.wait()
                    reader.join(timeout=5.0)
                    raise subprocess.TimeoutExpired(cmd, timeout, output="".join(chunks)) from None
    except BaseException:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        raise
    reader.join(timeout=30.0)
    pipe.close()
    if poll is not None:
        poll()
    return proc.returncode, "".join(chunks)
