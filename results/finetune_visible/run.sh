#!/bin/bash
# Fine-tuning where the reward can see success: reproduce_cpu.json's FLAP checkpoint fine-tuned on a seen pair
# (default reach-v3@corner, whose success is the hand's position, the most visible thing in the frame), FLAP
# (planner on) and Model-Free (planner off), reproduce_cpu.json's fine-tuning flags; then lerobot-eval of the
# pre-trained and the fine-tuned checkpoints, 50 episodes of 200 steps from seed 900000000 (no collection used
# them), planner on and off. Resumable: a finished cell is skipped.
# Usage: bash results/finetune_visible/run.sh RCPU WORK [TASK@CAMERA [TAG [finetuning flags...]]]
#   RCPU: a finished `lerobot-flap-reproduce --config_path=configs/reproduce_cpu.json` output folder
#   TAG: names the fine-tuning runs (WORK/ft/flap_TAG, ...) made with the flags after it
#   ONLY=model_free (environment): fine-tune Model-Free only; SEED (environment, default 1000): the fine-tuning
#   seed, which other than 1000 names the runs TAG_sSEED
set -euo pipefail
RCPU=$1; W=$2; PAIR=${3:-reach-v3@corner}; TAG=${4:+_$4}; shift $(( $# < 4 ? $# : 4 )); BIN=${BIN:-.venv/bin}
SEED=${SEED:-1000}; [ "$SEED" = 1000 ] || TAG=${TAG}_s$SEED
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=${OMP_NUM_THREADS:-2}
CKPT=$RCPU/stages/train/flap/seed1000/run/checkpoints/last/pretrained_model
DATA=$RCPU/stages/collect/data; TASK=${PAIR%@*}; CAM=${PAIR#*@}; mkdir -p "$W"
cell() {  # cell CKPT PLANNER NAME
  local out="$W/eval/$3_planner_$2"; [ -f "$out/eval_info.json" ] && return 0; rm -rf "$out"
  /usr/bin/time -f "%e s" -o "$W/eval_$3_planner_$2_time.txt" $BIN/lerobot-eval --policy.path="$1" \
    --policy.use_planner=$2 --policy.device=cpu --env.type=flap_metaworld --env.task=$TASK --env.camera=$CAM \
    --env.image_size=48 --env.episode_length=200 --eval.n_episodes=50 --eval.batch_size=10 \
    --eval.use_async_envs=false --seed=900000000 --output_dir="$out" > "$W/eval_$3_planner_$2.log" 2>&1
}
finetune() {  # finetune NAME PLANNER
  local ft="$W/ft/$1" r=; [ -f "$ft/done" ] && return 0; [ -d "$ft/checkpoints/last" ] && r=--resume=true
  /usr/bin/time -f "%e s" -o "$W/ft_$1_time.txt" $BIN/lerobot-flap-finetune --policy.path="$CKPT" \
    --policy.use_planner=$2 --dataset.repo_id=local/mw_cpu --dataset.root="$DATA" --env.type=flap_metaworld \
    --env.task=$TASK --env.camera=$CAM --env.image_size=48 --env.episode_length=200 --seed=$SEED \
    --output_dir="$ft" --policy.push_to_hub=false --online_episodes=50 --n_envs=5 --eval_every=25 \
    --eval_episodes=10 --batch_size=128 --updates_per_step=0.5 --policy.device=cpu $r "${FLAGS[@]}" > "$W/ft_$1.log" 2>&1
  touch "$ft/done"
}
FLAGS=("$@")
cell "$CKPT" true pretrained; cell "$CKPT" false pretrained
if [ "${ONLY:-}" != model_free ]; then
  finetune flap$TAG true; cell "$W/ft/flap$TAG/checkpoints/last/pretrained_model" true finetuned_flap$TAG
  cell "$W/ft/flap$TAG/checkpoints/last/pretrained_model" false finetuned_flap$TAG
fi
finetune model_free$TAG false
cell "$W/ft/model_free$TAG/checkpoints/last/pretrained_model" false finetuned_model_free$TAG
for f in "$W"/eval/*/eval_info.json; do
  python3 -c "import json,sys; print(sys.argv[2], json.load(open(sys.argv[1]))['overall']['pc_success'])" "$f" \
    "$(basename "$(dirname "$f")")"
done
