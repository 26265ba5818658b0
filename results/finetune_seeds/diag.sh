#!/bin/sh
# Model-Free's Task C fine-tuning of candidate 1 at seed 1000 (arm.sh model_free's), with an in-run evaluation and a
# checkpoint every 5 episodes (torch's default threads), then lerobot-eval of its checkpoints at 45 and 50
# episodes (one thread each, side by side). As run: OUT/mf_seed1000, OUT/eval_0000{45,50}.
# Usage: R=<run> OUT=<dir> sh results/finetune_seeds/diag.sh
set -e
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1
B=.venv/bin
S=$R/stages
C=$S/train/flap/seed1000/candidate1/run/checkpoints/last/pretrained_model
mkdir -p "$OUT"
if [ ! -d "$OUT/mf_seed1000/checkpoints/last" ]; then
    rm -rf "$OUT/mf_seed1000"
    python3 -c "import json,sys; print('\n'.join(json.load(open(sys.argv[1]))['command'][1:]))" \
        "$S/finetune/model_free/seed1000/flap-task-c@corner/stage.json" \
        | grep -v -e '--output_dir=' -e '--candidates=' -e '--policy.path=' -e '--seed=' > "$OUT/mf_seed1000.args"
    $B/lerobot-flap-finetune --policy.path="$C" --seed=1000 $(cat "$OUT/mf_seed1000.args") --eval_every=5 \
        --save_every=5 --output_dir="$OUT/mf_seed1000" > "$OUT/mf_seed1000.log" 2>&1
fi
for k in 000045 000050; do
    [ -f "$OUT/eval_$k/eval_info.json" ] || OMP_NUM_THREADS=1 $B/lerobot-eval \
        --policy.path="$OUT/mf_seed1000/checkpoints/$k/pretrained_model" --policy.use_planner=false \
        --env.type=flap_metaworld --env.task=flap-task-c --env.camera=corner --env.image_size=48 \
        --env.episode_length=400 --eval.n_episodes=50 --eval.batch_size=10 --eval.use_async_envs=false \
        --seed=900000000 --output_dir="$OUT/eval_$k" > "$OUT/eval_$k.log" 2>&1 &
done
wait
