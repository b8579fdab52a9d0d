#!/usr/bin/env bash
# The main job: installs what it needs (a venv in .venv), then runs the paper's Fig. 3(a) push
# recovery on the whole TOCABI (examples/push_recovery.py).
# Writes out/push_recovery.html (Meshcat recording, opens in any browser), .png and .npz.
# Extra arguments go to the example (e.g. `bash run_main.sh --out /tmp/out`).
set -euo pipefail
cd "$(dirname "$0")"
source scripts/ensure_venv.sh
exec "$PY" examples/push_recovery.py "$@"
