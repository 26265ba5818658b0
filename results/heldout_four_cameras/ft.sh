#!/bin/bash
# Fine-tune the run.sh checkpoint on the held-out pair: FLAP (planner on) and Model-Free (planner off), the
# reproduce_cpu.json fine-tuning flags, then lerobot-eval 50 episodes. Usage: bash ft.sh WORK NAME PLANNER [extra flags]
# CKPT (environment) fine-tunes another checkpoint, e.g. a latent.sh run's: CKPT=WORK/run_cos/checkpoints/last/pretrained_model
set -euo pipefail
W=$1; NAME=$2; PLANNER=$3; shift 3; HERE=$(cd "$(dirname "$0")" && pwd); BIN=${BIN:-.venv/bin}
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1
CKPT=${CKPT:-$W/run/checkpoints/last/pretrained_model}
FT="$W/ft/$NAME"; R=; [ -d "$FT/checkpoints/last" ] && R=--resume=true
if [ ! -f "$FT/done" ]; then
  /usr/bin/time -f "%e s" -o "$W/ft_${NAME}_time.txt" $BIN/lerobot-flap-finetune \
    --policy.path="$CKPT" --policy.use_planner=$PLANNER \
    --dataset.repo_id=local/mw_cams --dataset.root="$W/data" --env.type=flap_metaworld --env.task=drawer-open-v3 \
    --env.camera=corner3 --env.image_size=48 --env.episode_length=400 --seed=1000 --output_dir="$FT" \
    --policy.push_to_hub=false --online_episodes=50 --n_envs=5 --eval_every=25 --eval_episodes=10 --batch_size=128 \
    --updates_per_step=0.5 --policy.device=cpu $R "$@" > "$W/ft_${NAME}.log" 2>&1
  touch "$FT/done"
fi
bash "$HERE/eval.sh" "$FT/checkpoints/last/pretrained_model" drawer-open-v3@corner3 $PLANNER \
  "$W/eval/finetuned_$NAME" "$W/eval_finetuned_${NAME}_time.txt"
