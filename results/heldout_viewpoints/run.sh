#!/bin/bash
# results/heldout_four_cameras' study on data whose camera pose is drawn per episode (collect.json: 8 poses a
# camera, MetaWorld's own among them; the same episodes, seeds and noise otherwise), resumable (each stage is
# skipped once done). The evaluations use MetaWorld's own cameras. Usage: bash results/heldout_viewpoints/run.sh WORK
set -euo pipefail
W=$1; HERE=$(cd "$(dirname "$0")" && pwd); CAMS="$HERE/../heldout_four_cameras"; BIN=${BIN:-.venv/bin}
COLLECT="$HERE/../../configs/collect_viewpoints.json" bash "$CAMS/run.sh" "$W"
$BIN/python "$HERE/../heldout_cosine/gather.py" "$W" "$HERE"
