#!/bin/sh
# lerobot-eval of the configs/reproduce_tasks.json run R's second pre-trained candidate (the one every
# fine-tuning chose; the run's own cells are of the first): Tasks A and B with the planner on and off, and the
# behaviours they chain, drawer-close and push-puck. Two cells side by side, one thread each; a cell is
# skipped once its eval_info.json exists.
# Usage: R=<run> OUT=<dir> sh results/tasks_candidate1/run.sh
set -e
. results/tasks_cells.sh
PRE=$R/stages/train/flap/seed1000/candidate1/run/checkpoints/last/pretrained_model
ev() {  # ev TASK TAG FLAG...: into $OUT/TASK+TAG
    task=$1 name=$1+$2
    shift 2
    eval_cell "$OUT/$name" "$PRE" "$task" "$@"
}
mkdir -p "$OUT"
ev flap-task-a planner_on --policy.use_planner=true & ev flap-task-a planner_off --policy.use_planner=false &
wait
ev flap-task-b planner_on --policy.use_planner=true & ev flap-task-b planner_off --policy.use_planner=false &
wait
ev tabletop-push-puck planner_off --policy.use_planner=false &
ev tabletop-drawer-close planner_off --policy.use_planner=false &
wait
.venv/bin/python results/cells_json.py "$OUT"  # every cell's success rate and episodes -> $OUT/cells.json
