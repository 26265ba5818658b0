#!/bin/bash
# pi's moving average (--policy.iql.actor_ema=0.999) on configs/reproduce_viewpoints.json's recipe, against pi
# itself on the same pre-training. Usage: [SEED=1000] [FINETUNE=true] bash results/actor_ema/run.sh WORK [DATA_ROOT]
#   1. lerobot-flap-reproduce with results/actor_ema/config.json (reproduce_viewpoints.json plus the flag):
#      collection (or DATA_ROOT), pre-training, every cell with the average acting, both fine-tunings;
#   2. the same pre-trained checkpoint's cells with pi itself acting (--policy.iql.actor_ema=0), two at a time,
#      into WORK/raw/<pair>/planner_<on>, each skipped once its eval_info.json exists.
set -euo pipefail
WORK=$1; DATA=${2:-}; BIN=${BIN:-.venv/bin}; SEED=${SEED:-1000}; FINETUNE=${FINETUNE:-true}
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1
args=(--config_path=results/actor_ema/config.json --output_dir="$WORK/run" --seeds="[$SEED]" --finetune="$FINETUNE")
[ -n "$DATA" ] && args+=(--data_root="$DATA")
[ -d "$WORK/run" ] && args+=(--resume=true)  # rerunning the script resumes the run
$BIN/lerobot-flap-reproduce "${args[@]}"

CKPT=$WORK/run/stages/train/flap/seed$SEED/run/checkpoints/last/pretrained_model
raw_eval() {  # PAIR PLANNER
  local out=$WORK/raw/$1/planner_$2
  [ -f "$out/eval_info.json" ] && return 0
  rm -rf "$out"; mkdir -p "$(dirname "$out")"
  /usr/bin/time -f "%e s" -o "$out.time" $BIN/lerobot-eval --policy.path="$CKPT" --policy.iql.actor_ema=0 \
    --policy.use_planner="$2" --policy.device=cpu --env.type=flap_metaworld --env.task="${1%@*}" \
    --env.camera="${1#*@}" --env.image_size=48 --env.episode_length=400 --eval.n_episodes=50 \
    --eval.batch_size=10 --eval.use_async_envs=false --seed=900000000 --output_dir="$out" > "$out.log" 2>&1
}
export OMP_NUM_THREADS=1  # one thread each, two at a time (as lerobot-flap-reproduce's cells)
pairs=(drawer-open-v3@corner3:true drawer-open-v3@corner3:false drawer-open-v3@corner:false
       drawer-close-v3@corner:false button-press-v3@corner:false push-v3@corner:false reach-v3@corner:false
       drawer-close-v3@corner3:false)
for ((i = 0; i < ${#pairs[@]}; i += 2)); do
  a=${pairs[i]}; b=${pairs[i + 1]}
  raw_eval "${a%:*}" "${a#*:}" & first=$!
  raw_eval "${b%:*}" "${b#*:}" & second=$!
  wait $first; wait $second
done
