#!/bin/bash
# Why results/seen_recipe's two-camera data stays under results/push_data's one-camera push and reach: its
# pre-training again on the same data, one change at a time, the latent stage on the same VQ-VAE
# (--policy.backbone.init_from the seen_recipe run, no backbone stage) unless the change is the backbone's;
# the last checkpoint evaluated as seen_recipe's (results/seen_recipe/eval.sh: the five seen pairs at corner,
# 50 episodes of 200 steps).
#   bash results/seen_gap/run.sh SEEN_WORK VARIANT   # SEEN_WORK: a finished `results/seen_recipe/run.sh` WORK
#   SEED=1001 bash results/seen_gap/run.sh SEEN_WORK VARIANT   # another training seed (default 1000), in VARIANT_seed1001
# VARIANT:
#   constant     the base recipe's latent stage again on its VQ-VAE (43k latent steps, the constant learning rate):
#                the baseline beside cosine at another seed
#   wide256      the released code's width for Q, V and pi (--policy.iql.hidden_dims=[256,256]; FLAP's default
#                is the paper's [128,128]), 43k latent steps (seen_recipe's best length)
#   cosine       --policy.optimizer_lr_schedule=cosine: the learning rate annealed to 0 by the last step (IQL's
#                actor schedule), 43k latent steps: does a settled end of training stop single cells swinging?
#   corner_only  only the corner episodes (--dataset.episodes: 800 of the 1,500, push_data's composition),
#                60k latent steps (push_data's length): the two-camera VQ-VAE with one camera's latent stage
#   backbone6k   a VQ-VAE of its own with twice the backbone steps (6000: about push_data's 1.6 epochs of frames, at
#                two cameras' 1.9x the frames), then 43k latent steps
# Resumable: a finished training or evaluation is skipped, a killed training restarts.
set -euo pipefail
S=$1 VARIANT=$2 BIN=${BIN:-.venv/bin} SEED=${SEED:-1000}
W=$S/$VARIANT; [ "$SEED" = 1000 ] || W=${W}_seed$SEED
RUN=$W/run
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1
BACKBONE=(--policy.backbone.steps=0 "--policy.backbone.init_from=$S/run/checkpoints/046000/pretrained_model")
case $VARIANT in
  backbone6k) BACKBONE=(--policy.backbone.steps=6000) STEPS=49000 ARGS=() ;;
  constant) STEPS=43000 ARGS=() ;;
  wide256) STEPS=43000 ARGS=("--policy.iql.hidden_dims=[256,256]") ;;
  cosine) STEPS=43000 ARGS=(--policy.optimizer_lr_schedule=cosine) ;;
  corner_only)
    STEPS=60000
    episodes=$($BIN/python -c "import json, sys
rows = [json.loads(line) for line in open(sys.argv[1])]
print(json.dumps([r['episode_index'] for r in rows if r['camera'] == 'corner'], separators=(',', ':')))" \
      "$S/data/meta/flap_episodes.jsonl")
    ARGS=("--dataset.episodes=$episodes") ;;
  *) echo "unknown VARIANT '$VARIANT': use constant, wide256, cosine, corner_only or backbone6k" >&2; exit 2 ;;
esac
mkdir -p "$W"
final=$(printf %06d $STEPS)
if [ ! -e "$RUN/checkpoints/$final/pretrained_model/model.safetensors" ]; then
  rm -rf "$RUN"
  /usr/bin/time -f "train %e s" $BIN/lerobot-train --policy.type=flap --dataset.repo_id=local/mw_cpu \
    --dataset.root="$S/data" --output_dir="$RUN" --policy.push_to_hub=false --seed=$SEED --policy.device=cpu \
    --steps=$STEPS --batch_size=64 --save_freq=20000 --log_freq=1000 --num_workers=0 \
    "${BACKBONE[@]}" --policy.backbone.hidden_channels=32 --policy.affordance.dt=20 \
    --policy.iql.discount=0.98 --policy.planner.v_min=-20 --policy.planner.v_max=-5 --policy.use_state=true \
    --policy.iql.actor_reads_mean=true "${ARGS[@]}" > "$W/train.log" 2>&1
fi
bash results/seen_recipe/eval.sh "$RUN/checkpoints/$final/pretrained_model" "$W/eval_$final"
