#!/bin/bash
# Tasks A and B on the blue checkpoint: the paper's 4-subgoal planner pre-trained, then 50 online episodes of
# FLAP (planner on) and Model-Free (planner off) fine-tuning, each evaluated on 50 lerobot-eval episodes.
# Finished runs and cells are reused. Usage (repository root, after run.sh): bash results/tabletop_blue/finetune_tasks.sh WORKDIR
set -euo pipefail
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1
W=$1 BIN=.venv/bin CKPT=$1/run/checkpoints/063000/pretrained_model
$BIN/python results/push_data/eval50.py $CKPT $W/eval_tasks flap-task-a@corner flap-task-b@corner --planner
for t in a b; do
  for m in flap model_free; do
    P=$([ $m = flap ] && echo true || echo false)
    FT=$W/ft/task_${t}_${m}_seed1000
    if [ ! -e $FT/checkpoints/last/pretrained_model/model.safetensors ]; then
      start=$(date +%s)
      $BIN/lerobot-flap-finetune --policy.path=$CKPT --policy.use_planner=$P --dataset.repo_id=local/tabletop_blue \
        --dataset.root=$W/data --env.type=flap_metaworld --env.task=flap-task-$t --env.camera=corner \
        --env.image_size=48 --env.episode_length=400 --seed=1000 --output_dir=$FT --policy.push_to_hub=false \
        --online_episodes=50 --n_envs=5 --eval_every=25 --eval_episodes=10 --batch_size=128 --updates_per_step=0.5 \
        --policy.device=cpu > $FT.log 2>&1
      echo "$t $m finetune $(( $(date +%s) - start )) s"
    fi
    $BIN/python results/push_data/eval50.py $FT/checkpoints/last/pretrained_model $W/eval_ft/${t}_${m} flap-task-$t@corner \
      $([ $m = flap ] && echo --planner)
  done
done
