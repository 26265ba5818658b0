#!/bin/bash
# A latent stage beside results/push_data's FLAP on its VQ-VAE (--policy.backbone.init_from run.sh's checkpoint,
# no backbone stage), 60000 latent steps, run.sh's flags plus the given overrides; then eval50.py on the five
# seen pairs (400-step episodes) and results/seen_recipe/eval.sh (200-step episodes, session 26's rows).
#   bash results/push_data/variant.sh WORKDIR NAME [--policy.X=V ...]   # after run.sh WORKDIR
# gcbc.sh is NAME=gcbc with --policy.iql.awr_beta=1000; NAME=cosine with --policy.optimizer_lr_schedule=cosine.
# Output: WORKDIR/NAME (the run), WORKDIR/eval_NAME, WORKDIR/eval200_NAME. A finished stage is reused.
set -euo pipefail
W=$1 NAME=$2 BIN=.venv/bin; shift 2
source results/push_data/recipe.sh
CKPT=$W/$NAME/checkpoints/060000/pretrained_model
if [ ! -f "$CKPT/model.safetensors" ]; then
    rm -rf "${W:?}/$NAME"
    /usr/bin/time -f "train %e s" $BIN/lerobot-train "${RECIPE[@]}" --dataset.repo_id=local/push_data \
        --dataset.root="$W/data" --output_dir="$W/$NAME" --seed=1000 --steps=60000 --save_freq=60000 \
        --policy.backbone.steps=0 --policy.backbone.init_from="$W/run/checkpoints/063000/pretrained_model" "$@"
fi
$BIN/python results/push_data/eval50.py "$CKPT" "$W/eval_$NAME" $SEEN_PAIRS
bash results/seen_recipe/eval.sh "$CKPT" "$W/eval200_$NAME"
