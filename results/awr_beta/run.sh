#!/bin/bash
# AWR beta on reproduce_cpu's recipe: the broad data and FLAP pre-training exactly as
# `lerobot-flap-reproduce --config_path=configs/reproduce_cpu.json` runs them (the commands its stages.json
# records), then one latent stage per BETA:SEED on that run's VQ-VAE (as its gcbc stage: 20k latent steps,
# --policy.backbone.init_from), each evaluated with lerobot-eval on the five seen pairs at corner (50 episodes
# of 200 steps, the seeds reproduce_cpu's evaluations use). 0.01:1000 is the pre-training run itself.
#   bash results/awr_beta/run.sh WORK 0.01:1000 1.0:1000 0.01:1001 1.0:1001 0.1:1000
# Resumable: a finished collection, training or evaluation is skipped, a killed one restarts. At the end
# gather.py writes results/awr_beta/results.json and the table (also in WORK/summary.md).
set -euo pipefail
W=$1; shift; BIN=${BIN:-.venv/bin}; mkdir -p "$W"
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1
DATA=$W/data; BASE=$W/beta0.01_seed1000/run
COMMON=(--policy.type=flap --dataset.repo_id=local/mw_cpu --dataset.root="$DATA" --policy.push_to_hub=false
  --policy.device=cpu --batch_size=64 --log_freq=1000 --num_workers=2 --policy.backbone.hidden_channels=32
  --policy.affordance.dt=20 --policy.iql.discount=0.98 --policy.planner.v_min=-20 --policy.planner.v_max=-5
  --policy.use_state=true --policy.iql.actor_reads_mean=true)
if [ ! -e "$W/data.done" ]; then
  rm -rf "$DATA"
  $BIN/lerobot-flap-collect --config_path=configs/collect_cpu.json --repo_id=local/mw_cpu --root="$DATA" \
    "--holdout=[drawer-open-v3@corner3]" > "$W/collect.log" 2>&1
  touch "$W/data.done"
fi
if [ ! -e "$BASE/checkpoints/last/pretrained_model/model.safetensors" ]; then
  rm -rf "$BASE"
  $BIN/lerobot-train "${COMMON[@]}" --output_dir="$BASE" --seed=1000 --steps=23000 --save_freq=23000 \
    --policy.backbone.steps=3000 > "$W/train_base.log" 2>&1
fi
for spec in "$@"; do
  beta=${spec%%:*}; seed=${spec##*:}; out="$W/beta${beta}_seed$seed"
  ckpt="$out/run/checkpoints/last/pretrained_model"
  if [ ! -e "$ckpt/model.safetensors" ]; then
    rm -rf "$out/run"; mkdir -p "$out"
    $BIN/lerobot-train "${COMMON[@]}" --output_dir="$out/run" --seed="$seed" --steps=20000 --save_freq=20000 \
      --policy.backbone.steps=0 --policy.backbone.init_from="$BASE/checkpoints/last/pretrained_model" \
      --policy.iql.awr_beta="$beta" > "$out/train.log" 2>&1
  fi
  for task in drawer-open-v3 drawer-close-v3 button-press-v3 push-v3 reach-v3; do
    [ -e "$out/eval_$task/eval_info.json" ] && continue
    rm -rf "$out/eval_$task"
    $BIN/lerobot-eval --policy.path="$ckpt" --policy.use_planner=false --env.type=flap_metaworld --env.task=$task \
      --env.camera=corner --env.image_size=48 --env.episode_length=200 --eval.n_episodes=50 --eval.batch_size=10 \
      --seed=900000000 --output_dir="$out/eval_$task" > "$out/eval_$task.log" 2>&1
  done
done
python3 results/awr_beta/gather.py "$W" | tee "$W/summary.md"
