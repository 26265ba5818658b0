#!/bin/sh
# lerobot-eval of the configs/reproduce_tasks.json run R's second pre-trained candidate (the one every
# fine-tuning chose; the run's own cells are of the first): Tasks A and B with the planner on and off, and the
# behaviours they chain, drawer-close and push-puck. Two cells side by side, one thread each; a cell is
# skipped once its eval_info.json exists.
# Usage: R=<run> OUT=<dir> sh results/tasks_candidate1/run.sh
set -e
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1
PRE=$R/stages/train/flap/seed1000/candidate1/run/checkpoints/last/pretrained_model
ev() {  # ev TASK TAG FLAG...
    task=$1 name=$1+$2
    shift 2
    [ -f "$OUT/$name/eval_info.json" ] || .venv/bin/lerobot-eval --policy.path="$PRE" "$@" \
        --env.type=flap_metaworld --env.task="$task" --env.camera=corner --env.image_size=48 \
        --env.episode_length=400 --eval.n_episodes=50 --eval.batch_size=10 --eval.use_async_envs=false \
        --seed=900000000 --output_dir="$OUT/$name" > "$OUT/$name.log" 2>&1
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
