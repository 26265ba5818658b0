#!/bin/bash
# Tasks in TASKS (default: a b) on a tabletop checkpoint (default: results/tabletop_lift's, WORKDIR/run's last),
# 50 lerobot-eval episodes a cell (seeds 900000000-900000049): FLAP with 8 planned subgoals, FLAP with the
# paper's 4, Model-Free (planner off). Finished cells are reused.
# Usage (repository root, after run.sh): bash results/tabletop_lift/tasks.sh WORKDIR
set -euo pipefail
W=$1 BIN=.venv/bin TASKS=${TASKS:-a b}
CKPT=${CKPT:-$W/run/checkpoints/063000/pretrained_model}
PAIRS=$(for t in $TASKS; do echo "flap-task-$t@corner"; done)
$BIN/python results/push_data/eval50.py "$CKPT" "$W/eval_tasks" $PAIRS --planner --set=--policy.planner.num_subgoals=8
$BIN/python results/push_data/eval50.py "$CKPT" "$W/eval_tasks" $PAIRS
$BIN/python results/push_data/eval50.py "$CKPT" "$W/eval_tasks" $PAIRS --planner
