#!/bin/bash
# Fine-tune one reproduce_cpu-recipe checkpoint on the held-out pair drawer-open-v3@corner3 for EPISODES
# online episodes (reproduce_cpu.json fine-tunes for 50): FLAP (planner on) and Model-Free (planner off), with
# reproduce_cpu.json's other fine-tuning flags, then lerobot-eval 50 episodes of 200 steps on seeds the
# collection never used. Resumable: a finished fine-tuning or evaluation is skipped, a killed fine-tuning resumes.
#   bash results/long_finetune/run.sh WORK CKPT DATA_ROOT REPO_ID EPISODES
# e.g. CKPT = results/awr_beta's WORK/beta0.01_seed1000/run/checkpoints/last/pretrained_model, DATA_ROOT its
# WORK/data, REPO_ID local/mw_cpu.
set -euo pipefail
W=$1; CKPT=$2; DATA=$3; REPO=$4; N=$5; BIN=${BIN:-.venv/bin}; mkdir -p "$W"
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1
for spec in flap:true model_free:false; do
  name=${spec%%:*}; planner=${spec##*:}; ft="$W/ft_${name}_$N"
  if [ ! -e "$ft/done" ]; then
    resume=(); [ -d "$ft/checkpoints/last" ] && resume=(--resume=true)
    $BIN/lerobot-flap-finetune --policy.path="$CKPT" --policy.use_planner=$planner --dataset.repo_id="$REPO" \
      --dataset.root="$DATA" --env.type=flap_metaworld --env.task=drawer-open-v3 --env.camera=corner3 \
      --env.image_size=48 --env.episode_length=200 --seed=1000 --output_dir="$ft" --policy.push_to_hub=false \
      --online_episodes="$N" --n_envs=5 --eval_every=$((N / 4)) --eval_episodes=10 --batch_size=128 \
      --updates_per_step=0.5 --policy.device=cpu "${resume[@]}" >> "$W/ft_${name}_$N.log" 2>&1
    touch "$ft/done"
  fi
  out="$W/eval_${name}_$N"
  [ -e "$out/eval_info.json" ] && continue
  rm -rf "$out"
  $BIN/lerobot-eval --policy.path="$ft/checkpoints/last/pretrained_model" --policy.use_planner=$planner \
    --env.type=flap_metaworld --env.task=drawer-open-v3 --env.camera=corner3 --env.image_size=48 \
    --env.episode_length=200 --eval.n_episodes=50 --eval.batch_size=10 --seed=900000000 --output_dir="$out" \
    > "$out.log" 2>&1
done
