#!/bin/bash
# The whole study, resumable (each stage is skipped once done). Usage: bash results/heldout_cosine/run.sh WORK
# results/heldout_four_cameras' data and constant-rate run (20k latent steps), then a latent stage of 60k steps
# with the cosine schedule on its VQ-VAE; the held-out pair (planner off) at its 20k, 40k and 60k checkpoints,
# planner on at 60k, and the seen drawer-open@corner at 60k.
set -euo pipefail
W=$1; HERE=$(cd "$(dirname "$0")" && pwd); CAMS="$HERE/../heldout_four_cameras"; BIN=${BIN:-.venv/bin}
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1
bash "$CAMS/run.sh" "$W"
bash "$CAMS/latent.sh" "$W" cos60k --policy.optimizer_lr_schedule=cosine --steps=60000 --save_freq=20000 \
  --num_workers=0
evaluate() {  # checkpoint step, task@camera, planner
  bash "$CAMS/eval.sh" "$W/run_cos60k/checkpoints/$1/pretrained_model" $2 $3 "$W/eval/cos60k_$1/$2/planner_$3" \
    "$W/eval_cos60k_$1_$2_$3_time.txt"
}
evaluate 060000 drawer-open-v3@corner false
evaluate 040000 drawer-open-v3@corner3 false
evaluate 020000 drawer-open-v3@corner3 false
$BIN/python "$HERE/gather.py" "$W"
