"""The main job's console and its log file: a tool's output on the terminal, everything in ``log.txt``.

Inside :func:`console_session` the terminal (the console) shows only what :func:`echo` writes (a line when a
stage starts and one when it ends, the results table, the final hints), the progress bars of
:func:`progress`, each distinct warning or error once, and a failure's message with the log's path.
Everything, those lines included, goes to the log file: library output, ``print``, Python warnings, logging
records, child processes' output and what C libraries write to file descriptors 1 and 2 (SAPIEN, Vulkan,
video encoders), because the log file is ``dup2``-ed onto those descriptors for the session.

Outside a session the helpers fall back to plain behaviour (``print``, a tqdm bar on ``sys.stderr``), so the
stage functions work the same when a test or a script calls them directly.
"""

from __future__ import annotations

import ctypes
import io
import logging
import os
import re
import sys
import threading
import traceback
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import TextIO

from tqdm import tqdm

LOG_FORMAT = "%(asctime)s %(levelname)-7s %(name)s: %(message)s"
"""The format of logging records in the log file."""

_CONSOLE_LINE_MAX = 200
_NUMBER_RE = re.compile(r"\d+(?:\.\d+)?")
_QUOTED_RE = re.compile(r"'[^']*'|\"[^\"]*\"")
_PY_WARNING_RE = re.compile(r"^(?P<path>\S.*?\.py):(?P<line>\d+): (?P<cat>\w*Warning): (?P<msg>.*)$")
_BASIC_RE = re.compile(r"^(?P<level>WARNING|ERROR|CRITICAL):(?P<name>[\w.\-]+):(?P<msg>.*)$")
_LEROBOT_RE = re.compile(
    r"(?P<level>WARNING|ERROR|CRITICAL) \d{4}-\d\d-\d\d \d\d:\d\d:\d\d\s+"
    r"(?P<where>\S+?)(?::\d+)? (?P<msg>.*)$"
)

_ACTIVE: Console | None = None


def message_template(record: logging.LogRecord) -> str:
    """A record's template: its first line, numbers and quoted names masked (the de-duplication key)."""
    # A captured Python warning is one "%s" record: its text is the template.
    text = str(record.msg) if record.args and record.name != "py.warnings" else record.getMessage()
    lines = text.strip().splitlines()
    return _NUMBER_RE.sub("#", _QUOTED_RE.sub("'#'", lines[0] if lines else ""))


def _console_text(record: logging.LogRecord) -> str:
    """The one console line of a warning or error record (the log has it in full)."""
    lines = record.getMessage().strip().splitlines() or [""]
    first = lines[0]
    if record.name == "py.warnings":
        m = _PY_WARNING_RE.match(first)
        if m:  # "path:12: FutureWarning: text" (the next line is the warning's source line)
            return f"warning: {m['cat']}: {_cut(m['msg'])} ({Path(m['path']).name}:{m['line']})"
        return f"warning: {_cut(first)}"
    more = " [more in the log]" if len(lines) > 1 else ""
    return f"{record.levelname.lower()}: {_cut(first)}{more} ({record.name})"


def _cut(text: str, limit: int = _CONSOLE_LINE_MAX) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


def child_warning(line: str) -> logging.LogRecord | None:
    """A warning or error line of a child process's output as a record, or ``None`` for another line.

    Recognizes Python warnings (``path.py:12: UserWarning: text``), ``logging``'s default format
    (``WARNING:name:text``) and LeRobot's (``WARNING 2025-01-01 12:00:00 file.py:12 text``).
    """
    line = line.rstrip()
    if _PY_WARNING_RE.match(line):
        warning = {"name": "py.warnings", "levelno": logging.WARNING, "levelname": "WARNING"}
        return logging.makeLogRecord({**warning, "msg": line})
    m = _BASIC_RE.match(line) or _LEROBOT_RE.search(line)
    if m is None:
        return None
    name = m["name"] if "name" in m.groupdict() else f"lerobot:{m['where'].lstrip('.')}"
    level = {"levelno": logging.getLevelName(m["level"]), "levelname": m["level"]}
    return logging.makeLogRecord({"name": name, **level, "msg": m["msg"].strip()})


class _OnceHandler(logging.Handler):
    """Shows each distinct (logger, message template) record once on the console."""

    def __init__(self, console: Console) -> None:
        super().__init__(logging.WARNING)
        self.console = console

    def emit(self, record: logging.LogRecord) -> None:
        try:
            self.console.show_once(record)
        except Exception:  # a console problem must never break the run
            self.handleError(record)


class _ChildOutput(io.TextIOBase):
    """A child process's output: written to the log as it arrives; its warnings shown once on the console."""

    def __init__(self, console: Console) -> None:
        self.console = console
        self._partial = ""

    def writable(self) -> bool:
        return True

    def write(self, text: str) -> int:
        sys.stdout.write(text)
        if not self.console.verbose:
            lines = re.split(r"[\r\n]", self._partial + text)
            self._partial = lines.pop()
            for line in lines:
                record = child_warning(line)
                if record is not None:
                    self.console.show_once(record)
        return len(text)

    def flush(self) -> None:
        sys.stdout.flush()


class Progress:
    """A progress bar on the console (rate and ETA), fed counts (:meth:`update`) or totals (:meth:`set`)."""

    def __init__(self, bar: tqdm) -> None:
        self.bar = bar
        self._lock = threading.Lock()

    def update(self, n: int = 1) -> None:
        """Adds ``n`` done items (the ``on_sample`` / ``on_step`` callbacks)."""
        with self._lock:
            self.bar.update(n)

    def set(self, done: int, total: int | None = None) -> None:
        """Sets the done count (and the total), e.g. a step parsed from a child's log."""
        with self._lock:
            if total is not None and total != self.bar.total:
                self.bar.total = total
            if done > self.bar.n:
                self.bar.update(done - self.bar.n)

    def close(self) -> None:
        """Closes the bar (its last state stays on the console)."""
        with self._lock:
            self.bar.close()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class Console:
    """The state of one session (see :func:`console_session`).

    Attributes:
        log_path: the log file.
        stream: the console (a duplicate of the terminal's file descriptor 1).
        verbose: the console shows everything the log gets.
    """

    def __init__(self, log_path: Path, stream: TextIO, verbose: bool) -> None:
        self.log_path = log_path
        self.stream = stream
        self.verbose = verbose
        self._seen: set[tuple[str, str]] = set()
        self._lock = threading.Lock()

    @property
    def is_tty(self) -> bool:
        """Whether the console is a terminal (bars then redraw often; else rarely)."""
        try:
            return self.stream.isatty()
        except (ValueError, OSError):
            return False

    def write_console(self, text: str) -> None:
        """Writes a line on the console only, above any progress bar."""
        with self._lock:
            tqdm.write(text, file=self.stream)
            self.stream.flush()

    def show_once(self, record: logging.LogRecord) -> None:
        """Shows a warning or error record on the console unless one like it was shown already."""
        if self.verbose:
            return
        key = (record.name, message_template(record))
        with self._lock:
            if key in self._seen:
                return
            self._seen.add(key)
        self.write_console(_console_text(record))


def active() -> Console | None:
    """The running session, or ``None``."""
    return _ACTIVE


def echo(text: str = "") -> None:
    """Writes ``text`` on the console and in the log (``print`` outside a session)."""
    console = _ACTIVE
    if console is None:
        print(text, flush=True)
        return
    sys.stdout.write(text + "\n")
    sys.stdout.flush()
    if not console.verbose:  # in verbose mode the log is copied to the console already
        console.write_console(text)


def progress(total: int | None = None, desc: str = "", unit: str = "it", initial: int = 0) -> Progress:
    """A progress bar with rate and ETA on the console (on ``sys.stderr`` outside a session).

    Args:
        total: the expected count (``None``: unknown, or set later with :meth:`Progress.set`).
        desc: the bar's label.
        unit: what is counted (``sample``, ``step``, ``episode``).
        initial: the count already done.
    """
    console = _ACTIVE
    tty = console.is_tty if console is not None else sys.stderr.isatty()
    bar = tqdm(
        total=total,
        initial=initial,
        desc=f"  {desc}" if desc else None,
        unit=unit,
        file=console.stream if console is not None else sys.stderr,
        dynamic_ncols=tty,
        ncols=None if tty else 100,
        mininterval=0.5 if tty else 30.0,
        smoothing=0.1,
        leave=True,
    )
    return Progress(bar)


def child_output() -> TextIO | None:
    """Where a child process's output goes in a session (the log; its warnings once on the console).

    ``None`` outside a session: the caller keeps capturing the output as before.
    """
    console = _ACTIVE
    return _ChildOutput(console) if console is not None else None  # type: ignore[return-value]


def _flush_c_stdio() -> None:
    """Flushes C's ``stdout`` buffer, so native output written during the session lands in the log."""
    with suppress(OSError, AttributeError):
        ctypes.CDLL(None).fflush(None)


def _tee(read_fd: int, fds: tuple[int, ...]) -> None:
    """Copies a pipe to several file descriptors until its writers are gone (verbose mode)."""
    while True:
        try:
            data = os.read(read_fd, 65536)
        except OSError:
            return
        if not data:
            return
        for fd in fds:
            view = memoryview(data)
            while view:
                try:
                    view = view[os.write(fd, view) :]
                except OSError:
                    break


def short_error(exc: BaseException, tail: int = 6) -> str:
    """A failure's message for the console: its first line and, for a long one, its last lines."""
    if isinstance(exc, SystemExit):
        text = str(exc.code) if exc.code is not None else "exit"
    else:
        text = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
    lines = [line for line in text.splitlines() if line.strip()] or [text]
    if len(lines) <= tail + 1:
        return "\n".join(lines)
    return "\n".join([lines[0], "  ...", *lines[-tail:]])


@contextmanager
def console_session(
    log_path: str | Path, verbose: bool = False, name: str = "scvla-demo"
) -> Iterator[Console]:
    """Sends everything to ``log_path`` and keeps the console for :func:`echo`, bars and warnings.

    On entry the log file is created (truncated), a duplicate of file descriptor 1 becomes the console, the
    log is ``dup2``-ed onto descriptors 1 and 2 (child processes and C libraries write there), ``sys.stdout``
    and ``sys.stderr`` write to it, the root logger logs at ``INFO`` to it and shows warnings and errors once
    on the console, and Python warnings go through logging. On exit everything is restored. A failure is
    logged with its traceback, its message and ``full log: <path>`` are shown on the console, and it is
    raised again (marked with :func:`reported`, so the entry point exits without a second traceback).

    Args:
        log_path: the log file.
        verbose: also copy everything the log gets to the console (today's "print everything" behaviour).
        name: the program's name in the console's error line.

    Yields:
        The session's :class:`Console`.
    """
    global _ACTIVE
    if _ACTIVE is not None:
        raise RuntimeError("A console session is already running.")
    log_path = Path(log_path)
    log_path.parent.mkdir(parents=True, exist_ok=True)
    for stream in (sys.stdout, sys.stderr):
        with suppress(ValueError, OSError):
            stream.flush()
    _flush_c_stdio()
    log_fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_APPEND, 0o644)
    saved_fds = (os.dup(1), os.dup(2))
    console_stream = io.TextIOWrapper(
        io.FileIO(os.dup(1), "w", closefd=True), encoding="utf-8", errors="replace", line_buffering=True
    )
    tee_thread: threading.Thread | None = None
    if verbose:
        read_fd, write_fd = os.pipe()
        os.dup2(write_fd, 1)
        os.dup2(write_fd, 2)
        os.close(write_fd)
        tee_thread = threading.Thread(
            target=_tee, args=(read_fd, (log_fd, console_stream.fileno())), name="scvla-tee", daemon=True
        )
        tee_thread.start()
    else:
        read_fd = -1
        os.dup2(log_fd, 1)
        os.dup2(log_fd, 2)
    out = io.TextIOWrapper(
        io.FileIO(1, "w", closefd=False), encoding="utf-8", errors="replace", line_buffering=True,
        write_through=True,
    )  # fmt: skip
    saved_streams = (sys.stdout, sys.stderr)
    sys.stdout = sys.stderr = out
    console = Console(log_path, console_stream, verbose)
    root = logging.getLogger()
    saved_root = (root.level, list(root.handlers))
    for handler in saved_root[1]:
        root.removeHandler(handler)
    log_handler = logging.StreamHandler(out)
    log_handler.setFormatter(logging.Formatter(LOG_FORMAT))
    once_handler = _OnceHandler(console)
    root.addHandler(log_handler)
    root.addHandler(once_handler)
    root.setLevel(logging.INFO)
    captured_before = getattr(logging, "_warnings_showwarning", None) is not None
    logging.captureWarnings(True)
    _ACTIVE = console
    failure: BaseException | None = None
    try:
        yield console
    except BaseException as exc:
        failure = exc
        if not (isinstance(exc, SystemExit) and exc.code in (None, 0)):
            out.write(f"{name}: failed:\n")
            traceback.print_exception(exc, file=out)
        raise
    finally:
        _ACTIVE = None
        if not captured_before:
            logging.captureWarnings(False)
        root.removeHandler(log_handler)
        root.removeHandler(once_handler)
        for handler in saved_root[1]:
            root.addHandler(handler)
        root.setLevel(saved_root[0])
        with suppress(ValueError, OSError):
            out.flush()
        _flush_c_stdio()
        sys.stdout, sys.stderr = saved_streams
        os.dup2(saved_fds[0], 1)
        os.dup2(saved_fds[1], 2)
        for fd in saved_fds:
            os.close(fd)
        if tee_thread is not None:
            tee_thread.join(timeout=5.0)
            os.close(read_fd)
        os.close(log_fd)
        if failure is not None and not (isinstance(failure, SystemExit) and failure.code in (None, 0)):
            message = "interrupted" if isinstance(failure, KeyboardInterrupt) else short_error(failure)
            console_stream.write(f"{name}: error: {message}\nfull log: {log_path}\n")
            _mark_reported(failure)
        console_stream.flush()
        console_stream.close()


def _mark_reported(exc: BaseException) -> None:
    with suppress(AttributeError):  # an exception type without a __dict__ stays unmarked
        exc._scvla_reported = True  # type: ignore[attr-defined]


def reported(exc: BaseException) -> bool:
    """Whether a session showed this failure on the console already (the entry point then exits quietly)."""
    return bool(getattr(exc, "_scvla_reported", False))
