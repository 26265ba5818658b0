#!/bin/bash
# Seen pairs on reproduce_cpu's broad data (configs/collect_cpu.json: corner and corner3, the held-out pair
# out) with results/push_data's extra push and reach demonstrations (collect.json: 300 and 200 a pair, the
# rest 100), reproduce_cpu's pre-training flags but --num_workers=0 (benchmarks/train_workers.py) and 43k
# latent steps (checkpoints at 20k and 43k), each checkpoint evaluated with lerobot-eval on the five seen
# pairs at corner, planner off, 50 episodes of 200 steps from seed 900000000 (reproduce_cpu's evaluation).
#   bash results/seen_recipe/run.sh WORK [STEP ...]   # STEP: 023000 046000 (default: both, the last first)
#   bash results/seen_recipe/run.sh WORK 063000       # then: resume the run to 60k latent steps, evaluate
# Resumable: a finished collection, training or evaluation is skipped, a killed one restarts (the collection
# resumes). gather.py prints the table and writes results/seen_recipe/results.json.
set -euo pipefail
W=$1; shift; BIN=${BIN:-.venv/bin}; mkdir -p "$W"
STEPS=("${@:-046000 023000}"); STEPS=(${STEPS[@]})
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1
DATA=$W/data RUN=$W/run
if [ ! -e "$DATA/meta/flap_collection_summary.json" ]; then
  resume=false; [ -d "$DATA" ] && resume=true
  /usr/bin/time -f "collect %e s" $BIN/lerobot-flap-collect --config_path=results/seen_recipe/collect.json \
    --root="$DATA" --resume=$resume > "$W/collect.log" 2>&1
fi
if [ ! -e "$RUN/checkpoints/046000/pretrained_model/model.safetensors" ]; then
  rm -rf "$RUN"
  /usr/bin/time -f "train %e s" $BIN/lerobot-train --policy.type=flap --dataset.repo_id=local/mw_cpu \
    --dataset.root="$DATA" --output_dir="$RUN" --policy.push_to_hub=false --seed=1000 --policy.device=cpu \
    --steps=46000 --batch_size=64 --save_freq=23000 --log_freq=1000 --num_workers=0 \
    --policy.backbone.steps=3000 --policy.backbone.hidden_channels=32 --policy.affordance.dt=20 \
    --policy.iql.discount=0.98 --policy.planner.v_min=-20 --policy.planner.v_max=-5 --policy.use_state=true \
    --policy.iql.actor_reads_mean=true > "$W/train.log" 2>&1
fi
if [[ " ${STEPS[*]} " == *" 063000 "* && ! -e "$RUN/checkpoints/063000/pretrained_model/model.safetensors" ]]; then
  # 60k latent steps (results/push_data's length): LeRobot's resume from the 46,000-step checkpoint
  /usr/bin/time -f "train_more %e s" $BIN/lerobot-train --resume=true --steps=63000 \
    --config_path="$RUN/checkpoints/046000/pretrained_model/train_config.json" > "$W/train_more.log" 2>&1
fi
for step in "${STEPS[@]}"; do
  bash results/seen_recipe/eval.sh "$RUN/checkpoints/$step/pretrained_model" "$W/eval_$step"
done
