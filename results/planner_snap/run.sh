#!/bin/bash
# Tasks A, B, C with the pre-trained checkpoint CKPT (one that keeps dataset frames: keep_frames.py) with its
# subgoals snapped to the data (--policy.planner.snap=plan, =steps) at the paper's 4 subgoals and at 8:
# lerobot-eval, 50 episodes a cell on seeds from 900000000 (never collected), two cells side by side.
#   bash results/planner_snap/run.sh CKPT OUT [SNAP_MODES] [SUBGOALS]
set -euo pipefail
ckpt=$1 out=$2 modes=${3:-"plan steps"} subgoals=${4:-"4"}
source "$(dirname "$0")/../tasks_cells.sh"
mkdir -p "$out"
jobs=()
for k in $subgoals; do
    for task in flap-task-c flap-task-a flap-task-b; do
        for snap in $modes; do jobs+=("$task snap_${snap}_k$k --policy.planner.snap=$snap --policy.planner.num_subgoals=$k"); done
    done
done
for ((i = 0; i < ${#jobs[@]}; i += 2)); do
    cell ${jobs[i]} &
    [ -n "${jobs[i+1]:-}" ] && cell ${jobs[i+1]} &
    wait
done
print_cells
