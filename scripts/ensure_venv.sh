#!/usr/bin/env bash
# Creates .venv in the repo (if absent or stale) and installs cpstep with its test extra.
# Sourced by run_main.sh and run_tests.sh; needs only a python3 (3.11 or 3.12) and the network
# to the package registry.
#
# The interpreter: $CPSTEP_PYTHON if set; else the operating system's /usr/bin/python3 when it
# is 3.11 or 3.12 and has venv; else python3 on PATH. Distribution builds of CPython are
# usually compiled with profile-guided and link-time optimisation, a default pyenv or source
# build is not, and the closed loop's Python callbacks run measurably slower on the latter
# (docs/runs.md, Speed). A .venv made from another interpreter is made again.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$repo/.venv"
stamp="$venv/.cpstep-installed"

_cpstep_usable() {  # a 3.11 / 3.12 interpreter that can make a venv with pip
  "$1" -c 'import sys, venv, ensurepip; sys.exit(sys.version_info[:2] not in ((3, 11), (3, 12)))' \
    2>/dev/null
}
if [ -n "${CPSTEP_PYTHON:-}" ]; then
  base_python="$CPSTEP_PYTHON"
  if ! _cpstep_usable "$base_python"; then
    echo "CPSTEP_PYTHON=$base_python: must be a Python 3.11 or 3.12 with venv and ensurepip" >&2
    exit 2
  fi
elif [ -x /usr/bin/python3 ] && _cpstep_usable /usr/bin/python3; then
  base_python=/usr/bin/python3
else
  base_python="$(command -v python3)"
fi
base_real="$("$base_python" -c 'import os, sys; print(os.path.realpath(sys.executable))')"
if [ -x "$venv/bin/python" ]; then
  venv_real="$("$venv/bin/python" -c 'import os, sys; print(os.path.realpath(sys._base_executable))')"
  if [ "$venv_real" != "$base_real" ]; then
    echo "ensure_venv: .venv was made from $venv_real; making it again from $base_real" >&2
    rm -rf "$venv"
  fi
fi
if [ ! -x "$venv/bin/python" ]; then
  "$base_python" -m venv "$venv"
fi
if [ ! -f "$stamp" ] || [ "$repo/pyproject.toml" -nt "$stamp" ]; then
  "$venv/bin/python" -m pip install --quiet --upgrade pip
  "$venv/bin/python" -m pip install --quiet -e "$repo[test]"
  touch "$stamp"
fi
export MPLBACKEND=Agg
PY="$venv/bin/python"
