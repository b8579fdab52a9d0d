#!/usr/bin/env bash
# The test command: lint, format check, then the whole pytest suite.
# Slow physics tests run in their short form unless CPSTEP_FULL=1 is set.
# The tests run on 2 processes (pytest-xdist, one test file per process at a time, so that a
# file's shared simulations run once); CPSTEP_TEST_WORKERS=1 runs them in this process.
# Extra arguments go to pytest (e.g. `bash run_tests.sh -m "not slow"`).
set -euo pipefail
cd "$(dirname "$0")"
source scripts/ensure_venv.sh
"$venv/bin/ruff" check .
"$venv/bin/ruff" format --check .
workers="${CPSTEP_TEST_WORKERS:-2}"
if [ "$workers" = "1" ]; then
  "$PY" -m pytest "$@"
else
  "$PY" -m pytest -n "$workers" --dist loadfile "$@"
fi
