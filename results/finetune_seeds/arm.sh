#!/bin/sh
# One arm: METHOD's (flap, model_free) Task C fine-tuning of candidate 1 (CK=candidate0: the run's own
# checkpoint) alone, no candidate choice, the configs/reproduce_tasks.json run's own command (R: its output_dir)
# with FLAG... added,
# three fine-tuning seeds (SEEDS, default 1000 2000 3000), then lerobot-eval of each fine-tuned checkpoint
# without the planner (and with it for flap). Two jobs side by side, one thread each; a step is skipped once
# its output exists.
# Usage: R=<run> OUT=<dir> [CK=candidate0] [SEEDS="4000 5000 6000"] sh results/finetune_seeds/arm.sh NAME METHOD [FLAG...]
set -e
. results/tasks_cells.sh
B=.venv/bin
S=$R/stages
CK=${CK:-candidate1}
C=$S/train/flap/seed1000/run/checkpoints/last/pretrained_model
[ "$CK" = candidate1 ] && C=$S/train/flap/seed1000/candidate1/run/checkpoints/last/pretrained_model
arm=$1 method=$2
shift 2
mkdir -p "$OUT"
ev() {  # ev NAME CKPT PLANNER: Task C into $OUT/NAME
    eval_cell "$OUT/$1" "$2" flap-task-c --policy.use_planner="$3"
}
ft() {  # ft SEED FLAG...
    seed=$1 name=${CK}_${arm}_seed$1
    shift
    [ -d "$OUT/$name/checkpoints/last" ] && return
    rm -rf "$OUT/$name"
    finetune_args "$S/finetune/$method/seed1000/flap-task-c@corner/stage.json" > "$OUT/$name.args"
    $B/lerobot-flap-finetune --policy.path="$C" --seed="$seed" $(cat "$OUT/$name.args") "$@" \
        --output_dir="$OUT/$name" > "$OUT/$name.log" 2>&1
}
evs() {  # evs SEED: the cells of that seed's fine-tuned checkpoint
    ckpt=$OUT/${CK}_${arm}_seed$1/checkpoints/last/pretrained_model
    [ $method = flap ] && ev ${CK}_${arm}_seed$1_planner_on "$ckpt" true &
    ev ${CK}_${arm}_seed$1_planner_off "$ckpt" false &
    wait
}
read -r s1 s2 s3 <<SEEDS
${SEEDS:-1000 2000 3000}
SEEDS
ft $s1 "$@" & ft $s2 "$@" & wait
evs $s1
ft $s3 "$@" & evs $s2 & wait
evs $s3
