#!/bin/bash
# Tasks A, B, C with the pre-trained checkpoint CKPT under the released code's planner cost, at the checkpoint's
# subgoal timeout (dt) and at the released experiments' 60 steps: lerobot-eval, 50 episodes a cell on seeds from
# 900000000 (never collected), the reproduce run's flags, two cells side by side on one thread each.
#   bash results/planner_cost/run.sh CKPT OUT
set -euo pipefail
ckpt=$1 out=$2
source "$(dirname "$0")/../tasks_cells.sh"
mkdir -p "$out"
for task in flap-task-a flap-task-b flap-task-c; do
    cell "$task" released --policy.planner.cost=released &
    cell "$task" released_timeout60 --policy.planner.cost=released --policy.planner.timeout=60 &
    wait
done
print_cells
