#!/bin/bash
# Latent-stage variants on results/render_fix's backbone, evaluated with lerobot-eval (seen pairs, planner off).
# usage: run.sh NAME "EXTRA FLAGS" [TASKS...]
export MUJOCO_GL=egl HF_HUB_OFFLINE=1 PATH=$(git rev-parse --show-toplevel)/.venv/bin:$PATH
NAME=$1; EXTRA=$2; shift 2; TASKS=${@:-reach-v3 push-v3 drawer-close-v3 drawer-open-v3 button-press-v3}
BB=${BACKBONE:?the render_fix run: OUT/stages/train/flap/seed1000/run/checkpoints/last/pretrained_model}
DATA=${DATA:?the render_fix dataset (results/render_fix/collect.json)}; REPO=${REPO:-local/exp_fixed}; STEPS=${STEPS:-20000}
COMMON="--policy.type=flap --dataset.repo_id=$REPO --dataset.root=$DATA --policy.push_to_hub=false --seed=1000 --policy.device=cpu --steps=$STEPS --batch_size=64 --save_freq=$STEPS --log_freq=1000 --num_workers=2 --policy.backbone.steps=0 --policy.backbone.init_from=$BB --policy.backbone.hidden_channels=32 --policy.affordance.dt=20 --policy.iql.discount=0.98 --policy.planner.v_min=-20 --policy.planner.v_max=-5 --policy.use_state=true"
OUT=${VARIANTS:-outputs/variants}/$NAME
if [ ! -f $OUT/train_done ]; then
  rm -rf $OUT/run; mkdir -p $OUT
  echo "$(date) train $NAME: lerobot-train $COMMON $EXTRA --output_dir=$OUT/run"
  /usr/bin/time -f "%e s" lerobot-train $COMMON $EXTRA --output_dir=$OUT/run > $OUT/train.log 2>&1 && touch $OUT/train_done
  tail -1 $OUT/train.log
fi
for T in $TASKS; do
  E=$OUT/eval_$T
  [ -f $E/eval_info.json ] && continue
  rm -rf $E
  lerobot-eval --policy.path=$OUT/run/checkpoints/last/pretrained_model --policy.use_planner=false --policy.device=cpu --env.type=flap_metaworld --env.task=$T --env.camera=corner --env.episode_length=400 --eval.n_episodes=20 --eval.batch_size=10 --seed=900000000 --output_dir=$E > $OUT/eval_$T.log 2>&1
  echo "$(date) $NAME $T $(python3 -c "import json;print(json.load(open('$E/eval_info.json'))['overall']['pc_success'])")"
done
