#!/bin/bash
# Latent-stage variants on the data-scale run's backbone (--policy.backbone.init_from), evaluated with lerobot-eval.
# REPRO_OUT: the output folder of results/data_scale's lerobot-flap-reproduce; DATA_S: its dataset; VARIANTS: where these runs land
export MUJOCO_GL=egl HF_HUB_OFFLINE=1
cd "$(git rev-parse --show-toplevel)"  # the repository root
BIN=.venv/bin
BB=REPRO_OUT/stages/train/flap/seed1000/run/checkpoints/last/pretrained_model
COMMON="--policy.type=flap --dataset.repo_id=local/exp_s --dataset.root=DATA_S --policy.push_to_hub=false --seed=1000 --policy.device=cpu --steps=20000 --batch_size=64 --save_freq=20000 --log_freq=1000 --num_workers=2 --policy.backbone.steps=0 --policy.backbone.init_from=$BB --policy.backbone.hidden_channels=32 --policy.affordance.dt=20 --policy.iql.discount=0.98 --policy.planner.v_min=-20 --policy.planner.v_max=-5 --policy.use_state=true --policy.iql.actor_reads_mean=true"
for V in "gcbc_mu:--policy.iql.awr_beta=1e6" "iql_beta1_mu:--policy.iql.awr_beta=1.0"; do
  NAME=${V%%:*}; EXTRA=${V#*:}
  OUT=VARIANTS/$NAME
  if [ ! -f $OUT/train_done ]; then
    rm -rf $OUT/run; mkdir -p $OUT
    echo "$(date) train $NAME: $BIN/lerobot-train $COMMON $EXTRA --output_dir=$OUT/run"
    /usr/bin/time -f "%e s" $BIN/lerobot-train $COMMON $EXTRA --output_dir=$OUT/run > $OUT/train.log 2>&1 && touch $OUT/train_done
    tail -1 $OUT/train.log
  fi
  for T in drawer-open-v3 push-v3 drawer-close-v3 button-press-v3 reach-v3; do
    E=$OUT/eval_$T
    [ -f $E/eval_info.json ] && continue
    rm -rf $E
    $BIN/lerobot-eval --policy.path=$OUT/run/checkpoints/last/pretrained_model --policy.use_planner=false --policy.device=cpu --env.type=flap_metaworld --env.task=$T --env.camera=corner --env.episode_length=400 --eval.n_episodes=20 --eval.batch_size=10 --seed=900000000 --output_dir=$E > $OUT/eval_$T.log 2>&1
    echo "$(date) $NAME $T $(python3 -c "import json;print(json.load(open('$E/eval_info.json'))['overall']['pc_success'])")"
  done
done
