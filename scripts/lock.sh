#!/usr/bin/env bash
# Refresh requirements/lock.txt: resolve the project's dependencies afresh (the ranges in pyproject.toml) in
# a throw-away Python 3.12 venv with an empty pip cache, and write the exact version of every direct and
# transitive dependency. scripts/bootstrap.sh installs with it as a constraints file (`pip install -c`), so
# `make setup` gives every machine the environment the tests passed with.
#
# Usage: scripts/lock.sh            (or `make lock`), then run `make test` on the new lock before committing it.
# Environment: PYTHON (a Python 3.12), LOCK (default requirements/lock.txt).
set -euo pipefail
cd "$(dirname "$0")/.."
LOCK=${LOCK:-requirements/lock.txt}
# shellcheck source=scripts/find_python.sh
. scripts/find_python.sh
PY=$(find_python) || { echo "lock: ERROR: no Python 3.12 found; set PYTHON=/path/to/python3.12" >&2; exit 1; }
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
echo "lock: resolving in a fresh venv with an empty pip cache ($TMP)" >&2
"$PY" -m venv "$TMP/venv"
export PIP_CACHE_DIR="$TMP/pip-cache"
"$TMP/venv/bin/python" -m pip install -q --upgrade pip
"$TMP/venv/bin/python" -m pip install -q ".[test]"
PIP_VERSION=$("$TMP/venv/bin/python" -m pip --version | cut -d' ' -f2)
{
  echo "# The exact environment the tests passed with: constraints for \`pip install -c\` (scripts/bootstrap.sh)."
  echo "# Refresh with scripts/lock.sh (make lock); resolved $(date -u +%Y-%m-%d) with Python"\
       "$("$TMP/venv/bin/python" -c 'import platform; print(platform.python_version())') and pip $PIP_VERSION"\
       "on $(uname -s)-$(uname -m)."
  echo "# It includes sapien's opencv-python, which scripts/bootstrap.sh then removes in favour of the headless build."
  "$TMP/venv/bin/python" -m pip freeze --all --exclude lerobot_policy_scvla --exclude pip --exclude setuptools \
    --exclude wheel | LC_ALL=C sort -f
} > "$LOCK.tmp"
mv "$LOCK.tmp" "$LOCK"
echo "lock: wrote $LOCK ($(grep -vc '^#' "$LOCK") packages)" >&2
