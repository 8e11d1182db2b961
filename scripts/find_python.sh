# Sourced by scripts/bootstrap.sh and scripts/lock.sh: find_python prints the path of a Python 3.12
# (PYTHON if set, else python3.12 on PATH, else pyenv's or the system's), or fails.
find_python() {
  local c
  for c in "${PYTHON:-}" python3.12 "$HOME"/.pyenv/versions/3.12*/bin/python3.12 /usr/local/bin/python3.12 \
           /usr/bin/python3.12; do
    [[ -n "$c" ]] || continue
    if command -v "$c" >/dev/null 2>&1 && "$c" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 12))' \
        2>/dev/null; then
      command -v "$c"; return 0
    fi
  done
  return 1
}
