#!/bin/bash
# Held-out drawer-open-v3@corner3 with the behaviour seen at three other cameras (corner, corner2, topview)
# and drawer-close at all four. Usage: bash run.sh WORK   (each stage is skipped once its output exists)
# COLLECT (environment) collects with another config, e.g. COLLECT=configs/collect_viewpoints.json
set -euo pipefail
W=$1; HERE=$(cd "$(dirname "$0")" && pwd); BIN=${BIN:-.venv/bin}; COLLECT=${COLLECT:-$HERE/collect.json}
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1
mkdir -p "$W"
if [ ! -f "$W/collect.done" ]; then
  if [ -d "$W/data" ]; then R=--resume=true; else R=; fi
  /usr/bin/time -f "%e s" -o "$W/collect_time.txt" $BIN/lerobot-flap-collect --config_path="$COLLECT" --root="$W/data" $R
  touch "$W/collect.done"
fi
if [ ! -f "$W/train.done" ]; then
  rm -rf "$W/run"
  /usr/bin/time -f "%e s" -o "$W/train_time.txt" $BIN/lerobot-train --policy.type=flap --dataset.repo_id=local/mw_cams \
    --dataset.root="$W/data" --output_dir="$W/run" --policy.push_to_hub=false --seed=1000 --policy.device=cpu \
    --steps=23000 --batch_size=64 --save_freq=23000 --log_freq=1000 --num_workers=2 --policy.backbone.steps=3000 \
    --policy.backbone.hidden_channels=32 --policy.affordance.dt=20 --policy.iql.discount=0.98 \
    --policy.planner.v_min=-20 --policy.planner.v_max=-5 --policy.use_state=true \
    --policy.iql.actor_reads_mean=true > "$W/train_log.txt" 2>&1
  touch "$W/train.done"
fi
for pair in drawer-open-v3@corner3:false drawer-open-v3@corner3:true drawer-open-v3@corner:false drawer-close-v3@corner3:false; do
  p=${pair%%:*}; planner=${pair##*:}
  bash "$HERE/eval.sh" "$W/run/checkpoints/last/pretrained_model" $p $planner "$W/eval/$p/planner_$planner" \
    "$W/eval_${p}_${planner}_time.txt"
done
