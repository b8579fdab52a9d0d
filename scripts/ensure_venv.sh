#!/usr/bin/env bash
# Creates .venv in the repo (if absent or stale) and installs cpstep with its test extra.
# Sourced by run_main.sh and run_tests.sh; needs only python3 (3.11 or 3.12) and the network
# to the package registry.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$repo/.venv"
stamp="$venv/.cpstep-installed"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
if [ ! -f "$stamp" ] || [ "$repo/pyproject.toml" -nt "$stamp" ]; then
  "$venv/bin/python" -m pip install --quiet --upgrade pip
  "$venv/bin/python" -m pip install --quiet -e "$repo[test]"
  touch "$stamp"
fi
export MPLBACKEND=Agg
PY="$venv/bin/python"
