#!/bin/bash
# Tasks A, B, C on results/tabletop_push's checkpoint, 50 lerobot-eval episodes a cell (seeds 900000000-
# 900000049): pre-trained (FLAP: planner on; Model-Free: planner off) for the tasks in PRETRAINED (default
# a b c), then, for the tasks in TASKS (default a b), 50 online episodes of lerobot-flap-finetune for each of FLAP and Model-Free and lerobot-eval
# again. Finished evaluations and fine-tuning runs are reused.
# Usage (repository root, after run.sh): bash results/tabletop_push/tasks.sh WORKDIR
set -euo pipefail
W=$1 BIN=.venv/bin PRETRAINED=${PRETRAINED:-a b c} TASKS=${TASKS:-a b}
CKPT=$W/run/checkpoints/063000/pretrained_model
PAIRS=$(for t in $PRETRAINED; do echo "flap-task-$t@corner"; done)
$BIN/python results/push_data/eval50.py "$CKPT" "$W/eval_tasks" $PAIRS --planner
$BIN/python results/push_data/eval50.py "$CKPT" "$W/eval_tasks" $PAIRS
for t in $TASKS; do
    for planner in true false; do
        ft=$W/ft/task_$t-planner_$planner
        if [ ! -f "$ft/done" ]; then
            resume=false; [ -d "$ft/checkpoints/last" ] && resume=true
            /usr/bin/time -f "finetune task $t planner $planner %e s" $BIN/lerobot-flap-finetune \
                --policy.path="$CKPT" --policy.use_planner=$planner --dataset.repo_id=local/tabletop_push \
                --dataset.root="$W/data" --env.type=flap_metaworld --env.task=flap-task-$t --env.camera=corner \
                --env.image_size=48 --env.episode_length=400 --seed=1000 --output_dir="$ft" \
                --policy.push_to_hub=false --online_episodes=50 --n_envs=5 --eval_every=25 --eval_episodes=10 \
                --batch_size=128 --updates_per_step=0.5 --policy.device=cpu --resume=$resume
            touch "$ft/done"
        fi
        flag=""; [ $planner = true ] && flag=--planner
        $BIN/python results/push_data/eval50.py "$ft/checkpoints/last/pretrained_model" \
            "$W/eval_ft/task_$t-planner_$planner" "flap-task-$t@corner" $flag
    done
done
