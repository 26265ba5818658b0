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
PAIRS=${PAIRS:-drawer-open-v3@corner drawer-close-v3@corner button-press-v3@corner push-v3@corner reach-v3@corner}
if [ ! -f "$W/data/meta/flap_collection_summary.json" ]; then
    resume=false; [ -d "$W/data" ] && resume=true
    /usr/bin/time -f "collect %e s" $BIN/lerobot-flap-collect --config_path="$COLLECT" \
        --root="$W/data" --resume=$resume
fi
if [ ! -f "$RUN/checkpoints/063000/pretrained_model/model.safetensors" ]; then
    rm -rf "$RUN"
    /usr/bin/time -f "train %e s" $BIN/lerobot-train --policy.type=flap --dataset.repo_id="$REPO" \
        --dataset.root="$W/data" --output_dir="$RUN" --policy.push_to_hub=false --seed=$SEED \
        --policy.device=cpu --steps=63000 --batch_size=64 --save_freq=21000 --log_freq=1000 --num_workers=2 \
        --policy.backbone.steps=3000 --policy.backbone.hidden_channels=32 --policy.affordance.dt=20 \
        --policy.iql.discount=0.98 --policy.planner.v_min=-20 --policy.planner.v_max=-5 \
        --policy.use_state=true --policy.iql.actor_reads_mean=true
fi
$BIN/python results/push_data/eval50.py "$RUN/checkpoints/063000/pretrained_model" "$EVAL" $PAIRS
