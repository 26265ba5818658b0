#!/bin/bash
# Goal-conditioned BC beside results/push_data's FLAP: the same backbone (its VQ-VAE, --policy.backbone.init_from)
# and 60000 latent steps with AWR weights all about 1 (--policy.iql.awr_beta=1000). Usage: bash results/push_data/gcbc.sh WORKDIR
set -euo pipefail
W=$1 BIN=.venv/bin
PAIRS="drawer-open-v3@corner drawer-close-v3@corner button-press-v3@corner push-v3@corner reach-v3@corner"
if [ ! -f "$W/gcbc/checkpoints/060000/pretrained_model/model.safetensors" ]; then
    rm -rf "$W/gcbc"
    /usr/bin/time -f "train %e s" $BIN/lerobot-train --policy.type=flap --dataset.repo_id=local/push_data \
        --dataset.root="$W/data" --output_dir="$W/gcbc" --policy.push_to_hub=false --seed=1000 \
        --policy.device=cpu --steps=60000 --batch_size=64 --save_freq=60000 --log_freq=1000 --num_workers=2 \
        --policy.backbone.steps=0 --policy.backbone.init_from="$W/run/checkpoints/063000/pretrained_model" \
        --policy.backbone.hidden_channels=32 --policy.affordance.dt=20 \
        --policy.iql.discount=0.98 --policy.planner.v_min=-20 --policy.planner.v_max=-5 \
        --policy.use_state=true --policy.iql.actor_reads_mean=true --policy.iql.awr_beta=1000
fi
$BIN/python results/push_data/eval50.py "$W/gcbc/checkpoints/060000/pretrained_model" "$W/eval_gcbc" $PAIRS
