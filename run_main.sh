#!/usr/bin/env bash
# The main job: installs what it needs (a venv in .venv), then runs the main example.
# Writes out/<scenario>.html (Meshcat recording, opens in any browser) and out/<scenario>.png.
# Extra arguments go to the example (e.g. `bash run_main.sh --out /tmp/out`).
set -euo pipefail
cd "$(dirname "$0")"
source scripts/ensure_venv.sh
exec "$PY" examples/stand_and_push.py "$@"
