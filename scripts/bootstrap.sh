#!/usr/bin/env bash
# Make or reuse the project's Python 3.12 virtual environment, install the project into it, resolve the cv2
# clash, and set up a Vulkan render device for SAPIEN. Idempotent: a second run with an unchanged
# pyproject.toml only re-checks (seconds).
#
# Writes .venv/scvla-env.sh, which the Makefile sources before every command: it puts .venv/bin first on PATH
# and adds the lavapipe exports where the machine needs them. The same lines are appended to
# .venv/bin/activate, so `source .venv/bin/activate` gives an interactive shell the same environment.
#
# Environment: SCVLA_VENV (default .venv), PYTHON (a Python 3.12 to make the venv with),
#              SCVLA_VULKAN_DIR (where lavapipe goes; default ~/.cache/lerobot_scvla/vulkan).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
VENV=${SCVLA_VENV:-.venv}
note() { echo "bootstrap: $*" >&2; }

# shellcheck source=scripts/find_python.sh
. scripts/find_python.sh

# 1. The venv.
if [[ ! -x "$VENV/bin/python" ]]; then
  PY=$(find_python) || { note "ERROR: no Python 3.12 found (LeRobot 0.6.1 needs it). Install one" \
    "(e.g. 'pyenv install 3.12') or set PYTHON=/path/to/python3.12."; exit 1; }
  note "making $VENV with $PY"
  "$PY" -m venv "$VENV"
fi
"$VENV/bin/python" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 12))' || {
  note "ERROR: $VENV is not a Python 3.12 venv; remove it and rerun."; exit 1; }

# 2. The project, reinstalled only when pyproject.toml or the lock changed (the stamp holds their hash).
#    requirements/lock.txt pins every direct and transitive dependency to the versions the tests passed with
#    (scripts/lock.sh refreshes it); SCVLA_LOCK=none resolves the pyproject.toml ranges afresh instead.
LOCK=${SCVLA_LOCK:-requirements/lock.txt}
PIP_LOCK=()
if [[ "$LOCK" != none ]]; then
  [[ -f "$LOCK" ]] || { note "ERROR: no lock file $LOCK (run scripts/lock.sh, or SCVLA_LOCK=none)"; exit 1; }
  PIP_LOCK=(-c "$LOCK")
fi
STAMP="$VENV/.scvla-install-stamp"
HASH=$(cat pyproject.toml "${LOCK/#none//dev/null}" | sha256sum | cut -d' ' -f1)
if [[ "$(cat "$STAMP" 2>/dev/null)" != "$HASH" ]] || ! "$VENV/bin/python" -c 'import lerobot_policy_scvla' \
    2>/dev/null; then
  note "installing the project into $VENV with ${LOCK} (first time: torch and LeRobot, about 3 GB, a few minutes)"
  "$VENV/bin/python" -m pip install -q --upgrade pip
  "$VENV/bin/python" -m pip install -q "${PIP_LOCK[@]}" -e ".[test]"
  # sapien 3.0.3 depends on the GUI opencv-python, whose cv2 overwrites LeRobot's headless build and links
  # the system's libGL and glib. SC-VLA uses no OpenCV GUI (and no sapien module that needs one), so the
  # headless build wins, deliberately: remove the GUI build, then reinstall the headless one's files.
  if "$VENV/bin/python" -m pip show -q opencv-python >/dev/null 2>&1; then
    "$VENV/bin/python" -m pip uninstall -q -y opencv-python
    "$VENV/bin/python" -m pip install -q --force-reinstall --no-deps "${PIP_LOCK[@]}" \
      "opencv-python-headless>=4.9,<4.14"
  fi
  "$VENV/bin/python" -c 'import cv2' || { note "ERROR: import cv2 failed after install"; exit 1; }
  echo "$HASH" > "$STAMP"
fi

# 3. A render device: scripts/setup_vulkan.sh prints the exports (none on a machine with a GPU driver).
EXPORTS=$(PYTHON="$VENV/bin/python" scripts/setup_vulkan.sh) || {
  note "WARNING: no Vulkan device could be set up; rendering (and the render tests) will fail."
  note "         Run scripts/setup_vulkan.sh --check to see why."; EXPORTS=""; }

# 4. FFmpeg for torchcodec. LeRobot decodes video with torchcodec, which loads FFmpeg's shared libraries
#    (4 to 8) from the system; a fresh machine has none, and LeRobot then logs five tracebacks whenever it
#    probes torchcodec. PyAV's wheel carries FFmpeg's libraries (under mangled names): link them under
#    their sonames in $VENV/ffmpeg-libs and put that folder on LD_LIBRARY_PATH, unless torchcodec already
#    loads (a system FFmpeg). Nothing is downloaded. If torchcodec still cannot load, SC-VLA uses PyAV.
FFMPEG_EXPORT=""
SITE=$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
if ! "$VENV/bin/python" -c 'import torchcodec' >/dev/null 2>&1 && [[ -d "$SITE/av.libs" ]]; then
  FF="$ROOT/$VENV/ffmpeg-libs"
  rm -rf "$FF" && mkdir -p "$FF"
  for f in "$SITE"/av.libs/*; do ln -s "$f" "$FF/"; done  # the libraries' own dependencies ($ORIGIN)
  for f in "$SITE"/av.libs/lib{avutil,avcodec,avformat,avdevice,avfilter,swscale,swresample}-*.so.*; do
    [[ -e "$f" ]] || continue
    name=$(basename "$f"); base=${name%%-*}; major=$(echo "$name" | sed -E 's/.*\.so\.([0-9]+).*/\1/')
    ln -sf "$f" "$FF/$base.so.$major"
  done
  if LD_LIBRARY_PATH="$FF${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}" "$VENV/bin/python" -c 'import torchcodec' \
      >/dev/null 2>&1; then
    FFMPEG_EXPORT="export LD_LIBRARY_PATH=\"$FF\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}\""
    note "torchcodec decodes video with PyAV's FFmpeg libraries ($FF)"
  else
    rm -rf "$FF"
    note "torchcodec cannot load PyAV's FFmpeg libraries either; video is decoded with PyAV (scvla-doctor)"
  fi
fi

# 5. The environment the Makefile and `source .venv/bin/activate` apply.
ENV_FILE="$VENV/scvla-env.sh"
{
  echo "# Written by scripts/bootstrap.sh: the environment SC-VLA's processes run in."
  echo "export PATH=\"$ROOT/$VENV/bin:\$PATH\""
  if [[ -n "$EXPORTS" ]]; then echo "$EXPORTS"; fi
  if [[ -n "$FFMPEG_EXPORT" ]]; then echo "$FFMPEG_EXPORT"; fi
} > "$ENV_FILE"
ACTIVATE="$VENV/bin/activate"
if ! grep -q "scvla-env.sh" "$ACTIVATE"; then
  printf '\n# lerobot_scvla: render-device exports (scripts/bootstrap.sh)\n[ -f "%s" ] && . "%s"\n' \
    "$ROOT/$ENV_FILE" "$ROOT/$ENV_FILE" >> "$ACTIVATE"
fi
note "ready: $VENV ($("$VENV/bin/python" --version)); environment in $ENV_FILE"
