#!/bin/bash
# Task C again on today's code, with fine-tuning's AWR beta 1.0 (its default since session 39): the
# tabletop_hold collection, its pre-training (the lerobot-train command lerobot-flap-reproduce runs for
# results/tabletop_hold/config.json), lerobot-eval of Task C pre-trained (FLAP with the planner, Model-Free
# without), then 50 online episodes of each and lerobot-eval again; 50 episodes a cell.
# Each finished stage is reused. Usage (repository root): bash results/tasks_abc/beta1.sh WORKDIR [FT_SEED]
# TRAIN_SEED (environment, default 1000) is lerobot-train's --seed; WORKDIR/data may link to another run's collection.
set -euo pipefail
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1
W=$1 SEED=${2:-1000} TRAIN_SEED=${TRAIN_SEED:-1000} BIN=.venv/bin
CKPT=$W/run/checkpoints/last/pretrained_model
if [ ! -f "$W/data/meta/flap_collection_summary.json" ]; then
  resume=false; [ -d "$W/data" ] && resume=true
  /usr/bin/time -f "collect %e s" $BIN/lerobot-flap-collect --config_path=results/tabletop_hold/collect.json \
    --root="$W/data" --num_processes=2 --resume=$resume
fi
if [ ! -f "$CKPT/model.safetensors" ]; then
  rm -rf "$W/run"
  /usr/bin/time -f "train %e s" $BIN/lerobot-train --policy.type=flap --dataset.repo_id=local/tabletop_hold \
    --dataset.root="$W/data" --output_dir="$W/run" --policy.push_to_hub=false --seed=$TRAIN_SEED --policy.device=cpu \
    --steps=23000 --batch_size=64 --save_freq=23000 --log_freq=1000 --num_workers=2 --policy.backbone.steps=3000 \
    --policy.backbone.hidden_channels=32 --policy.affordance.dt=20 --policy.iql.discount=0.98 \
    --policy.planner.v_min=-20 --policy.planner.v_max=-5 --policy.use_state=true --policy.iql.actor_reads_mean=true \
    > "$W/train.log" 2>&1
fi
$BIN/python results/push_data/eval50.py "$CKPT" "$W/eval_pre" flap-task-c@corner --planner
$BIN/python results/push_data/eval50.py "$CKPT" "$W/eval_pre" flap-task-c@corner
for m in flap model_free; do
  P=$([ $m = flap ] && echo true || echo false)
  FT=$W/ft/${m}_seed$SEED; mkdir -p "$W/ft"
  if [ ! -f "$FT/done" ]; then
    R=; [ -d "$FT/checkpoints/last" ] && R=--resume=true
    /usr/bin/time -f "finetune $m %e s" $BIN/lerobot-flap-finetune --policy.path="$CKPT" --policy.use_planner=$P \
      --dataset.repo_id=local/tabletop_hold --dataset.root="$W/data" --env.type=flap_metaworld --env.task=flap-task-c \
      --env.camera=corner --env.image_size=48 --env.episode_length=400 --seed=$SEED --output_dir="$FT" \
      --policy.push_to_hub=false --online_episodes=50 --n_envs=5 --eval_every=25 --eval_episodes=10 --batch_size=128 \
      --updates_per_step=0.5 --policy.device=cpu $R > "$FT.log" 2>&1
    touch "$FT/done"
  fi
  $BIN/python results/push_data/eval50.py "$FT/checkpoints/last/pretrained_model" "$W/eval_ft_${m}_seed$SEED" \
    flap-task-c@corner $([ $m = flap ] && echo --planner)
done
