#!/bin/bash
# A second latent stage on the run.sh checkpoint's VQ-VAE (latent stage only) with extra flags, then the
# held-out pair with the planner on and off. Outputs: WORK/run_NAME, WORK/eval/NAME/... Usage:
#   bash latent.sh WORK sv --policy.planner.separate_value=true   # the released code's planning value
#   bash latent.sh WORK l1 --policy.affordance.recon=smooth_l1     # the released code's affordance error
set -euo pipefail
W=$1; NAME=$2; shift 2; HERE=$(cd "$(dirname "$0")" && pwd); BIN=${BIN:-.venv/bin}
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1
if [ ! -f "$W/train_${NAME}.done" ]; then
  rm -rf "$W/run_${NAME}"
  /usr/bin/time -f "%e s" -o "$W/train_${NAME}_time.txt" $BIN/lerobot-train --policy.type=flap --dataset.repo_id=local/mw_cams \
    --dataset.root="$W/data" --output_dir="$W/run_${NAME}" --policy.push_to_hub=false --seed=1000 --policy.device=cpu \
    --steps=20000 --batch_size=64 --save_freq=20000 --log_freq=1000 --num_workers=2 --policy.backbone.steps=0 \
    --policy.backbone.init_from="$W/run/checkpoints/last/pretrained_model" \
    --policy.backbone.hidden_channels=32 --policy.affordance.dt=20 --policy.iql.discount=0.98 \
    --policy.planner.v_min=-20 --policy.planner.v_max=-5 --policy.use_state=true \
    --policy.iql.actor_reads_mean=true "$@" > "$W/train_${NAME}_log.txt" 2>&1
  touch "$W/train_${NAME}.done"
fi
for planner in true false; do
  bash "$HERE/eval.sh" "$W/run_${NAME}/checkpoints/last/pretrained_model" drawer-open-v3@corner3 $planner \
    "$W/eval/${NAME}/drawer-open-v3@corner3/planner_$planner" "$W/eval_${NAME}_${planner}_time.txt"
done
