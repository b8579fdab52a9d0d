#!/usr/bin/env bash
# The test command: lint, format check, then the whole pytest suite.
# Slow physics tests run in their short form unless CPSTEP_FULL=1 is set.
# Extra arguments go to pytest (e.g. `bash run_tests.sh -m "not slow"`).
set -euo pipefail
cd "$(dirname "$0")"
source scripts/ensure_venv.sh
"$venv/bin/ruff" check .
"$venv/bin/ruff" format --check .
"$PY" -m pytest "$@"
