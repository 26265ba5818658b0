#!/bin/bash
# Tasks A, B, C with the pre-trained checkpoint CKPT under the released code's planner cost, at the checkpoint's
# subgoal timeout (dt) and at the released experiments' 60 steps: lerobot-eval, 50 episodes a cell on seeds from
# 900000000 (never collected), the reproduce run's flags, two cells side by side on one thread each.
#   bash results/planner_cost/run.sh CKPT OUT
set -euo pipefail
ckpt=$1 out=$2
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1
cell() {  # TASK TAG FLAGS...
    local task=$1 tag=$2 dir="$out/$1+$2"; shift 2
    [ -f "$dir/eval_info.json" ] && return
    .venv/bin/lerobot-eval --policy.path="$ckpt" --policy.use_planner=true --env.type=flap_metaworld \
        --env.task="$task" --env.camera=corner --env.image_size=48 --env.episode_length=400 --eval.n_episodes=50 \
        --eval.batch_size=10 --eval.use_async_envs=false --seed=900000000 --output_dir="$dir" "$@" > "$dir.log" 2>&1
}
mkdir -p "$out"
for task in flap-task-a flap-task-b flap-task-c; do
    cell "$task" released --policy.planner.cost=released &
    cell "$task" released_timeout60 --policy.planner.cost=released --policy.planner.timeout=60 &
    wait
done
for f in "$out"/*/eval_info.json; do
    python3 -c "import json,sys; print(sys.argv[2], json.load(open(sys.argv[1]))['overall']['pc_success'])" "$f" "$(basename "$(dirname "$f")")"
done
