#!/bin/bash
# The 2-hour budget's two cuts, measured on the reproduce_cpu run's FLAP checkpoint (RUN: its output_dir):
# lerobot-eval on the held-out pair with 200-step episodes, and both fine-tunings with 200-step episodes
# (the first builds the feature cache and keeps it on disk, the second reads it). Outputs under WORK.
# Usage: bash results/reproduce_cpu/session20_400_steps/budget.sh RUN WORK
set -euo pipefail
RUN=$1; W=$2; BIN=${BIN:-.venv/bin}; mkdir -p "$W"
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1 LEROBOT_FLAP_CACHE="$W/feature_cache"
CKPT="$RUN/stages/train/flap/seed1000/run/checkpoints/last/pretrained_model"
ENV="--env.type=flap_metaworld --env.task=drawer-open-v3 --env.camera=corner3 --env.image_size=48 --env.episode_length=200"
/usr/bin/time -f "%e s" -o "$W/eval200_time.txt" $BIN/lerobot-eval --policy.path="$CKPT" --policy.use_planner=false \
  --policy.device=cpu $ENV --eval.n_episodes=50 --eval.batch_size=10 --seed=900000000 --output_dir="$W/eval200" \
  > "$W/eval200.log" 2>&1
for run in model_free:false flap:true; do
  name=${run%%:*}; planner=${run##*:}
  /usr/bin/time -f "%e s" -o "$W/ft200_${name}_time.txt" $BIN/lerobot-flap-finetune --policy.path="$CKPT" \
    --policy.use_planner=$planner --dataset.repo_id=local/mw_cpu --dataset.root="$RUN/stages/collect/data" $ENV \
    --seed=1000 --output_dir="$W/ft200_$name" --policy.push_to_hub=false --online_episodes=50 --n_envs=5 \
    --eval_every=25 --eval_episodes=10 --batch_size=128 --updates_per_step=0.5 --policy.device=cpu \
    > "$W/ft200_$name.log" 2>&1
done
