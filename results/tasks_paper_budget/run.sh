#!/bin/sh
# Task C fine-tuned for the paper's online budget, 500 episodes a run, FLAP and Model-Free side by side (one
# thread each), from a pre-trained checkpoint of the configs/reproduce_tasks.json run R: CK=candidate0 (its
# own, 2% / 0% pre-trained: the paper's near-zero start) or CK=candidate1. Each run takes R's own fine-tuning
# command for its method (no choice among candidates) with --online_episodes=500 --eval_every=50
# --save_every=50; a killed run resumes from its last checkpoint. Then lerobot-eval of each fine-tuned
# checkpoint, FLAP's with the planner and without. EPISODES sets another budget, and FLAG... are added to both
# runs (their folders then named ${CK}_TAG_<method>).
# Usage: R=<run> OUT=<dir> [CK=candidate0] [SEED=1000] [EPISODES=500] [TAG=name] sh results/tasks_paper_budget/run.sh [FLAG...]
set -e
. results/tasks_cells.sh
B=.venv/bin
S=$R/stages
CK=${CK:-candidate0} SEED=${SEED:-1000} EPISODES=${EPISODES:-500}
P=$CK${TAG:+_$TAG}  # the runs' and cells' name prefix
C=$S/train/flap/seed1000/run/checkpoints/last/pretrained_model
[ "$CK" = candidate1 ] && C=$S/train/flap/seed1000/candidate1/run/checkpoints/last/pretrained_model
mkdir -p "$OUT"
ft() {  # ft METHOD FLAG...: its run into $OUT/${P}_METHOD
    method=$1 name=${P}_$1
    shift
    [ -f "$OUT/$name.done" ] && return
    resume=false
    [ -d "$OUT/$name/checkpoints/last" ] && resume=true
    # a FLAG replaces the run's own value of that field
    finetune_args "$S/finetune/$method/seed1000/flap-task-c@corner/stage.json" --online_episodes --eval_every "$@" \
        > "$OUT/$name.args"
    $B/lerobot-flap-finetune --policy.path="$C" --seed="$SEED" $(cat "$OUT/$name.args") --online_episodes=$EPISODES \
        --eval_every=50 --save_every=50 "$@" --output_dir="$OUT/$name" --resume=$resume >> "$OUT/$name.log" 2>&1
    touch "$OUT/$name.done"
}
ev() {  # ev NAME CKPT PLANNER: Task C into $OUT/NAME
    eval_cell "$OUT/$1" "$2" flap-task-c --policy.use_planner="$3"
}
ft flap "$@" & ft model_free "$@" & wait
last=checkpoints/last/pretrained_model
ev ${P}_flap_planner_on "$OUT/${P}_flap/$last" true & ev ${P}_flap_planner_off "$OUT/${P}_flap/$last" false &
wait
ev ${P}_model_free_planner_off "$OUT/${P}_model_free/$last" false
