#!/bin/bash
# lerobot-eval of one checkpoint on the five seen pairs at corner, planner off, 50 episodes of 200 steps from
# seed 900000000 (reproduce_cpu's evaluation; the collection never used these seeds). A finished pair is skipped.
#   bash results/seen_recipe/eval.sh CHECKPOINT_DIR OUT_DIR [TASK ...]   # default: all five
set -euo pipefail
CKPT=$1 OUT=$2 BIN=${BIN:-.venv/bin}; shift 2
TASKS=("${@:-drawer-open-v3 drawer-close-v3 button-press-v3 push-v3 reach-v3}"); TASKS=(${TASKS[@]})
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1
mkdir -p "$OUT"
for task in "${TASKS[@]}"; do
  [ -e "$OUT/$task/eval_info.json" ] && continue
  rm -rf "${OUT:?}/$task"
  /usr/bin/time -f "eval %e s" -o "$OUT/$task.time" $BIN/lerobot-eval \
    --policy.path="$CKPT" --policy.use_planner=false \
    --env.type=flap_metaworld --env.task=$task --env.camera=corner --env.image_size=48 \
    --env.episode_length=200 --eval.n_episodes=50 --eval.batch_size=10 --seed=900000000 \
    --output_dir="$OUT/$task" > "$OUT/$task.log" 2>&1
done
