#!/bin/sh
# Follow-ups on one configs/reproduce_tasks.json run (R: its output_dir), each a Task C fine-tuning that is the
# run's own command with one change: FLAP at Model-Free's AWR beta 1.0, FLAP with a trust region of 100 to the
# pre-trained pi (configs/reproduce_viewpoints.json's), Model-Free with fine-tuning seed 2000; then the
# fine-tuned checkpoints with the planner the other way, and the run's second candidate pre-trained. Each step
# is skipped once its output exists.
# Usage: R=<run> OUT=<dir> sh results/reproduce_tasks_home/followup.sh
set -e
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1
B=.venv/bin
S=$R/stages
CAND=$S/train/flap/seed1000/candidate1/run/checkpoints/last/pretrained_model
mkdir -p "$OUT"
ev() {  # ev NAME CKPT PLANNER TASK: one lerobot-eval cell, 50 episodes of 400 steps from seed 900000000
    [ -f "$OUT/$1/eval_info.json" ] || OMP_NUM_THREADS=1 $B/lerobot-eval --policy.path="$2" --policy.use_planner="$3" \
        --env.type=flap_metaworld --env.task="$4" --env.camera=corner --env.image_size=48 --env.episode_length=400 \
        --eval.n_episodes=50 --eval.batch_size=10 --eval.use_async_envs=false --seed=900000000 \
        --output_dir="$OUT/$1" > "$OUT/$1.log" 2>&1
}
ft() {  # ft NAME METHOD FLAG...: the run's Task C fine-tuning of METHOD (flap, model_free) with FLAG... after it
    name=$1 method=$2
    shift 2
    [ -d "$OUT/$name/checkpoints/last" ] && return
    rm -rf "$OUT/$name"
    python3 -c "import json,sys; print('\n'.join(json.load(open(sys.argv[1]))['command'][1:]))" \
        "$S/finetune/$method/seed1000/flap-task-c@corner/stage.json" | grep -v -- '--output_dir=' > "$OUT/$name.args"
    $B/lerobot-flap-finetune $(cat "$OUT/$name.args") --output_dir="$OUT/$name" "$@" > "$OUT/$name.log" 2>&1
}
ft flap_beta1 flap --policy.iql.awr_beta=1.0
ev flap_beta1_planner_on "$OUT/flap_beta1/checkpoints/last/pretrained_model" true flap-task-c &
ev model_free_finetuned_planner_on "$S/finetune/model_free/seed1000/flap-task-c@corner/checkpoints/last/pretrained_model" true flap-task-c &
wait
ev candidate1_task_c_planner_on "$CAND" true flap-task-c &
ev candidate1_task_c_planner_off "$CAND" false flap-task-c &
wait
ft flap_trust100 flap --trust_region=100
ft model_free_seed2000 model_free --seed=2000
ev flap_trust100_planner_on "$OUT/flap_trust100/checkpoints/last/pretrained_model" true flap-task-c &
ev model_free_seed2000_planner_off "$OUT/model_free_seed2000/checkpoints/last/pretrained_model" false flap-task-c &
wait
ev flap_finetuned_planner_off "$S/finetune/flap/seed1000/flap-task-c@corner/checkpoints/last/pretrained_model" false flap-task-c
