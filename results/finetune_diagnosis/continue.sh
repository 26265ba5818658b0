#!/bin/bash
# Continue results/heldout_four_cameras' pre-training (run.sh's checkpoint, 23000 steps) for 5000 more latent
# steps with lerobot-train --resume, without fine-tuning, then lerobot-eval on the held-out pair (planner
# off, 50 episodes). Usage: bash continue.sh WORK   (WORK: run.sh's work dir)
set -euo pipefail
W=$1; BIN=${BIN:-.venv/bin}
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1
rm -rf "$W/run_more"; cp -r "$W/run" "$W/run_more"; ln -sfn 023000 "$W/run_more/checkpoints/last"
python3 - "$W" <<'PY'
import json, sys
p = f"{sys.argv[1]}/run_more/checkpoints/023000/pretrained_model/train_config.json"
c = json.load(open(p)); c["output_dir"] = f"{sys.argv[1]}/run_more"; json.dump(c, open(p, "w"), indent=2)
PY
$BIN/lerobot-train --config_path="$W/run_more/checkpoints/last/pretrained_model/train_config.json" --resume=true \
  --steps=28000 --save_freq=5000 > "$W/train_more_log.txt" 2>&1
$BIN/lerobot-eval --policy.path="$W/run_more/checkpoints/last/pretrained_model" --policy.use_planner=false \
  --policy.device=cpu --env.type=flap_metaworld --env.task=drawer-open-v3 --env.camera=corner3 --env.image_size=48 \
  --env.episode_length=400 --eval.n_episodes=50 --eval.batch_size=10 --seed=900000000 \
  --output_dir="$W/eval/more_28000" > "$W/eval_more.log" 2>&1
