# Sourced by results/*/run.sh scripts that evaluate Tasks A, B, C cell by cell (planner_cost, planner_snap).
# Needs $ckpt (the pre-trained checkpoint) and $out (one folder a cell) set by the caller.
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1

# cell TASK TAG FLAGS...: lerobot-eval with the planner on, 50 episodes on seeds from 900000000 (never collected),
# the reproduce run's flags plus FLAGS, into $out/TASK+TAG (skipped once its eval_info.json exists)
cell() {
    local task=$1 tag=$2 dir="$out/$1+$2"; shift 2
    [ -f "$dir/eval_info.json" ] && return
    .venv/bin/lerobot-eval --policy.path="$ckpt" --policy.use_planner=true --env.type=flap_metaworld \
        --env.task="$task" --env.camera=corner --env.image_size=48 --env.episode_length=400 --eval.n_episodes=50 \
        --eval.batch_size=10 --eval.use_async_envs=false --seed=900000000 --output_dir="$dir" "$@" > "$dir.log" 2>&1
}

# print_cells: each finished cell's name and success rate (%)
print_cells() {
    for f in "$out"/*/eval_info.json; do
        python3 -c "import json,sys; print(sys.argv[2], json.load(open(sys.argv[1]))['overall']['pc_success'])" \
            "$f" "$(basename "$(dirname "$f")")"
    done
}
