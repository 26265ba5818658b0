#!/bin/sh
# Task C fine-tuning from a fixed pre-trained checkpoint, no candidate choice, over fine-tuning seeds: FLAP
# (the planner explores, AWR beta 0.01) against Model-Free (no planner, beta 1.0), each the configs/
# reproduce_tasks.json run's own command otherwise (R: that run's output_dir). Each fine-tuned FLAP checkpoint
# is evaluated with the planner and without it (the released code's evaluation), Model-Free's without;
# 50 lerobot-eval episodes of 400 steps from seed 900000000. Two fine-tunings, then three cells, side by side, one thread each; a step is
# skipped once its output exists.
# Usage: R=<run> OUT=<dir> sh results/finetune_seeds/run.sh
set -e
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1
B=.venv/bin
S=$R/stages
mkdir -p "$OUT"
ev() {  # ev NAME CKPT PLANNER
    [ -f "$OUT/$1/eval_info.json" ] || $B/lerobot-eval --policy.path="$2" --policy.use_planner="$3" \
        --env.type=flap_metaworld --env.task=flap-task-c --env.camera=corner --env.image_size=48 \
        --env.episode_length=400 --eval.n_episodes=50 --eval.batch_size=10 --eval.use_async_envs=false \
        --seed=900000000 --output_dir="$OUT/$1" > "$OUT/$1.log" 2>&1
}
ft() {  # ft NAME METHOD CKPT SEED: METHOD's (flap, model_free) Task C fine-tuning of CKPT alone, seeded SEED
    [ -d "$OUT/$1/checkpoints/last" ] && return
    rm -rf "$OUT/$1"
    python3 -c "import json,sys; print('\n'.join(json.load(open(sys.argv[1]))['command'][1:]))" \
        "$S/finetune/$2/seed1000/flap-task-c@corner/stage.json" \
        | grep -v -e '--output_dir=' -e '--candidates=' -e '--policy.path=' -e '--seed=' > "$OUT/$1.args"
    $B/lerobot-flap-finetune --policy.path="$3" --seed="$4" $(cat "$OUT/$1.args") --output_dir="$OUT/$1" \
        > "$OUT/$1.log" 2>&1
}
last() { echo "$OUT/$1/checkpoints/last/pretrained_model"; }
for ck in candidate1 candidate0; do
    if [ $ck = candidate0 ]; then C=$S/train/flap/seed1000/run/checkpoints/last/pretrained_model
    else C=$S/train/flap/seed1000/candidate1/run/checkpoints/last/pretrained_model; fi
    for seed in 1000 2000 3000; do
        ft ${ck}_flap_seed$seed flap "$C" $seed &
        ft ${ck}_model_free_seed$seed model_free "$C" $seed &
        wait
        ev ${ck}_flap_seed${seed}_planner_on "$(last ${ck}_flap_seed$seed)" true &
        ev ${ck}_flap_seed${seed}_planner_off "$(last ${ck}_flap_seed$seed)" false &
        ev ${ck}_model_free_seed${seed}_planner_off "$(last ${ck}_model_free_seed$seed)" false &
        wait
    done
done
