# Sourced by the results/*/ scripts that evaluate or fine-tune the tabletop tasks (planner_cost, planner_snap,
# planner_handover, tasks_candidate1, tasks_paper_budget, finetune_seeds/arm.sh).
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1

# eval_cell DIR CKPT TASK FLAGS...: lerobot-eval of CKPT on TASK at corner with FLAGS (the planner's setting
# among them), 50 episodes of 400 steps on seeds from 900000000 (never collected), the reproduce run's flags,
# into DIR, its log DIR.log (skipped once its eval_info.json exists)
eval_cell() {
    local dir=$1 ckpt=$2 task=$3; shift 3
    [ -f "$dir/eval_info.json" ] && return
    .venv/bin/lerobot-eval --policy.path="$ckpt" "$@" --env.type=flap_metaworld --env.task="$task" \
        --env.camera=corner --env.image_size=48 --env.episode_length=400 --eval.n_episodes=50 --eval.batch_size=10 \
        --eval.use_async_envs=false --seed=900000000 --output_dir="$dir" > "$dir.log" 2>&1
}

# cell TASK TAG FLAGS...: eval_cell of $ckpt with the planner on, into $out/TASK+TAG
cell() {
    local task=$1 tag=$2; shift 2
    eval_cell "$out/$task+$tag" "$ckpt" "$task" --policy.use_planner=true "$@"
}

# print_cells: each finished cell's name and success rate (%)
print_cells() {
    for f in "$out"/*/eval_info.json; do
        python3 -c "import json,sys; print(sys.argv[2], json.load(open(sys.argv[1]))['overall']['pc_success'])" \
            "$f" "$(basename "$(dirname "$f")")"
    done
}

# finetune_args STAGE_JSON FIELD...: the fine-tuning command a reproduce stage recorded, one argument a line,
# without its --output_dir, --candidates, --policy.path and --seed, nor the FIELDs given (--name or --name=value)
finetune_args() {
    local stage=$1; shift
    python3 - "$stage" "$@" <<'PY'
import json, sys
drop = {"--output_dir", "--candidates", "--policy.path", "--seed", *(f.split("=", 1)[0] for f in sys.argv[2:])}
for arg in json.load(open(sys.argv[1]))["command"][1:]:
    if arg.split("=", 1)[0] not in drop:
        print(arg)
PY
}
