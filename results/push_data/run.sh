#!/bin/bash
# More push and reach demonstrations on results/gradual_push's recipe, with results/latent_steps's 60k latent
# steps in one pre-training. Usage (repository root): bash results/push_data/run.sh WORKDIR
# COLLECT, REPO and PAIRS (environment) point it at another collection (results/tabletop_push/run.sh).
# SEED (environment, default 1000) is lerobot-train's --seed; another seed trains into WORKDIR/run_seed$SEED and
# evaluates into WORKDIR/eval_063000_seed$SEED, on the same data.
# Each stage is reused when finished: the collection resumes, training is skipped once its last checkpoint
# exists, evaluations reuse finished pairs.
set -euo pipefail
W=$1 BIN=.venv/bin
COLLECT=${COLLECT:-results/push_data/collect.json} REPO=${REPO:-local/push_data}
SEED=${SEED:-1000} RUN=$W/run EVAL=$W/eval_063000
[ "$SEED" = 1000 ] || { RUN=$W/run_seed$SEED EVAL=$W/eval_063000_seed$SEED; }
source results/push_data/recipe.sh
PAIRS=${PAIRS:-$SEEN_PAIRS}
if [ ! -f "$W/data/meta/flap_collection_summary.json" ]; then
    resume=false; [ -d "$W/data" ] && resume=true
    /usr/bin/time -f "collect %e s" $BIN/lerobot-flap-collect --config_path="$COLLECT" \
        --root="$W/data" --resume=$resume
fi
if [ ! -f "$RUN/checkpoints/063000/pretrained_model/model.safetensors" ]; then
    rm -rf "$RUN"
    /usr/bin/time -f "train %e s" $BIN/lerobot-train "${RECIPE[@]}" --dataset.repo_id="$REPO" \
        --dataset.root="$W/data" --output_dir="$RUN" --seed=$SEED --steps=63000 --save_freq=21000 \
        --policy.backbone.steps=3000
fi
$BIN/python results/push_data/eval50.py "$RUN/checkpoints/063000/pretrained_model" "$EVAL" $PAIRS
