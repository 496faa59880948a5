#!/usr/bin/env bash
# Installs Blender as a Python module (PyPI `bpy`, pinned below) into tools/.venv-blender,
# for tools/blender_check.py (run by tools/interop.mjs). Idempotent: a venv that already
# has the pinned version is kept, so a second run takes a second.
#
#   bash tools/setup-blender.sh            # creates/updates tools/.venv-blender
#   PYTHON=/path/to/python3.11 bash tools/setup-blender.sh
#
# bpy wheels exist for exactly one CPython minor version per Blender release: bpy 5.0.x
# is built for CPython 3.11, so this needs a python3.11 with venv (found on PATH, in
# ~/.pyenv/versions, or /usr/bin; or set PYTHON).
# The wheel is ~375 MB (the venv ~600 MB); pip runs with --no-cache-dir, so nothing is
# cached outside the repository folder.
set -euo pipefail

# The pins (bpy and its dependencies) are in tools/blender-requirements.txt.
BPY_VERSION="5.0.1"

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.venv-blender"

python="${PYTHON:-}"
if [ -z "$python" ]; then
  # PATH first (pyenv's shims, if any), then pyenv's own 3.11 builds, then Debian 12's.
  for cand in python3.11 python3 "$HOME"/.pyenv/versions/3.11*/bin/python3.11 /usr/bin/python3.11; do
    if command -v "$cand" >/dev/null 2>&1 &&
      "$cand" -c 'import sys, venv, ensurepip; sys.exit(0 if sys.version_info[:2] == (3, 11) else 1)' 2>/dev/null; then
      python="$(command -v "$cand")"
      break
    fi
  done
fi
if [ -z "$python" ]; then
  echo "setup-blender.sh: needs CPython 3.11 (bpy $BPY_VERSION has wheels for 3.11 only); set PYTHON" >&2
  exit 1
fi

# The venv is kept when it was completed from the same requirements (stamp written last).
stamp="$venv/.requirements.sha256"
want="$(sha256sum "$here/blender-requirements.txt" | cut -d' ' -f1)"
if [ -x "$venv/bin/python" ] && [ "$(cat "$stamp" 2>/dev/null)" = "$want" ]; then
  echo "setup-blender.sh: bpy $BPY_VERSION already in $venv"
  exit 0
fi

echo "setup-blender.sh: creating $venv with $("$python" --version) and bpy==$BPY_VERSION"
rm -rf "$venv"
"$python" -m venv "$venv"
export PIP_DISABLE_PIP_VERSION_CHECK=1
"$venv/bin/python" -m pip install --quiet --no-input --no-cache-dir \
  -r "$here/blender-requirements.txt"
"$venv/bin/python" -c "import bpy; print('setup-blender.sh: bpy', bpy.app.version_string, 'ready')"
echo "$want" >"$stamp"
