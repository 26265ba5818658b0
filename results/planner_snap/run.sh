#!/bin/bash
# Tasks A, B, C with the pre-trained checkpoint CKPT (one that keeps dataset frames: keep_frames.py) with its
# subgoals snapped to the data (--policy.planner.snap=plan, =steps) at the paper's 4 subgoals and at 8:
# lerobot-eval, 50 episodes a cell on seeds from 900000000 (never collected), two cells side by side.
#   bash results/planner_snap/run.sh CKPT OUT [SNAP_MODES] [SUBGOALS]
set -euo pipefail
ckpt=$1 out=$2 modes=${3:-"plan steps"} subgoals=${4:-"4"}
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1
cell() {  # TASK TAG FLAGS...
    local task=$1 tag=$2 dir="$out/$1+$2"; shift 2
    [ -f "$dir/eval_info.json" ] && return
    .venv/bin/lerobot-eval --policy.path="$ckpt" --policy.use_planner=true --env.type=flap_metaworld \
        --env.task="$task" --env.camera=corner --env.image_size=48 --env.episode_length=400 --eval.n_episodes=50 \
        --eval.batch_size=10 --eval.use_async_envs=false --seed=900000000 --output_dir="$dir" "$@" > "$dir.log" 2>&1
}
mkdir -p "$out"
jobs=()
for k in $subgoals; do
    for task in flap-task-c flap-task-a flap-task-b; do
        for snap in $modes; do jobs+=("$task snap_${snap}_k$k --policy.planner.snap=$snap --policy.planner.num_subgoals=$k"); done
    done
done
for ((i = 0; i < ${#jobs[@]}; i += 2)); do
    cell ${jobs[i]} &
    [ -n "${jobs[i+1]:-}" ] && cell ${jobs[i+1]} &
    wait
done
for f in "$out"/*/eval_info.json; do
    python3 -c "import json,sys; print(sys.argv[2], json.load(open(sys.argv[1]))['overall']['pc_success'])" "$f" "$(basename "$(dirname "$f")")"
done
