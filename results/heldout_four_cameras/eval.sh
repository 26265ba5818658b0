#!/bin/bash
# One lerobot-eval cell of these studies: CKPT on TASK@CAMERA with the planner on or off, 50 episodes of 400
# steps from seed 900000000, into OUT (skipped once OUT/eval_info.json exists); the wall time goes to TIME
# (gather.py reads WORK/*_time.txt), the log beside it. Usage: bash eval.sh CKPT TASK@CAMERA PLANNER OUT TIME
set -euo pipefail
CKPT=$1; PAIR=$2; PLANNER=$3; OUT=$4; TIME=$5; BIN=${BIN:-.venv/bin}
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1
[ -f "$OUT/eval_info.json" ] && exit 0
rm -rf "$OUT"
/usr/bin/time -f "%e s" -o "$TIME" $BIN/lerobot-eval --policy.path="$CKPT" --policy.use_planner=$PLANNER \
  --policy.device=cpu --env.type=flap_metaworld --env.task=${PAIR%@*} --env.camera=${PAIR#*@} --env.image_size=48 \
  --env.episode_length=400 --eval.n_episodes=50 --eval.batch_size=10 --seed=900000000 --output_dir="$OUT" \
  > "${TIME%_time.txt}.log" 2>&1
