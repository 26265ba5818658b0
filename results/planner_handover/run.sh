#!/bin/sh
# lerobot-eval of Task C with the planner handing over to the goal once V(z_s, z_g) >= H
# (--policy.planner.handover_value), on the configs/reproduce_tasks.json run R's checkpoints: its second
# pre-trained candidate (with the planner as it was, and without, too), and FLAP's Task C fine-tuned checkpoint
# (FT; the run has its cells without the handover). Two cells side by side, one thread each; a cell is skipped
# once its eval_info.json exists.
# Usage: R=<run> OUT=<dir> [FT=<fine-tuned pretrained_model>] sh results/planner_handover/run.sh
set -e
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1
PRE=$R/stages/train/flap/seed1000/candidate1/run/checkpoints/last/pretrained_model
FT=${FT:-$R/stages/finetune/flap/seed1000/flap-task-c@corner/checkpoints/last/pretrained_model}
ev() {  # ev NAME CKPT FLAG...
    name=$1 ckpt=$2
    shift 2
    [ -f "$OUT/$name/eval_info.json" ] || .venv/bin/lerobot-eval --policy.path="$ckpt" "$@" \
        --env.type=flap_metaworld --env.task=flap-task-c --env.camera=corner --env.image_size=48 \
        --env.episode_length=400 --eval.n_episodes=50 --eval.batch_size=10 --eval.use_async_envs=false \
        --seed=900000000 --output_dir="$OUT/$name" > "$OUT/$name.log" 2>&1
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
