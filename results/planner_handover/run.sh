#!/bin/sh
# lerobot-eval of Task C with the planner handing over to the goal once V(z_s, z_g) >= H
# (--policy.planner.handover_value), on the configs/reproduce_tasks.json run R's checkpoints: its second
# pre-trained candidate (with the planner as it was, and without, too), and FLAP's Task C fine-tuned checkpoint
# (FT; the run has its cells without the handover). Two cells side by side, one thread each; a cell is skipped
# once its eval_info.json exists.
# Usage: R=<run> OUT=<dir> [FT=<fine-tuned pretrained_model>] sh results/planner_handover/run.sh
set -e
. results/tasks_cells.sh
PRE=$R/stages/train/flap/seed1000/candidate1/run/checkpoints/last/pretrained_model
FT=${FT:-$R/stages/finetune/flap/seed1000/flap-task-c@corner/checkpoints/last/pretrained_model}
ev() {  # ev NAME CKPT FLAG...: Task C into $OUT/NAME
    name=$1 ckpt=$2
    shift 2
    eval_cell "$OUT/$name" "$ckpt" flap-task-c "$@"
}
mkdir -p "$OUT"
ev pretrained_planner_on "$PRE" --policy.use_planner=true &  # the baseline (the run has the fine-tuned one's)
ev pretrained_planner_off "$PRE" --policy.use_planner=false &
wait
for h in -20 -15 -10; do
    ev pretrained_handover$h "$PRE" --policy.use_planner=true --policy.planner.handover_value=$h &
    ev finetuned_handover$h "$FT" --policy.use_planner=true --policy.planner.handover_value=$h &
    wait
done
.venv/bin/python results/cells_json.py "$OUT"  # every cell's success rate and episodes -> $OUT/cells.json
