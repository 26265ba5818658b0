#!/bin/bash
# usage (from the repository root): R=<reproduce output>/stages DATA=<its dataset root> W=<dir> SCHED=constant|cosine \
#   SEEDS="1000 1001 1002" bash results/latent_rerun/rerun.sh
# For each training seed: the latent stage of configs/reproduce_viewpoints.json once more (20k steps, the same flags
# and seed), on the VQ-VAE of that seed's reproduce checkpoint (--policy.backbone.init_from, 0 backbone steps), with
# --policy.optimizer_lr_schedule=SCHED; then lerobot-eval on the held-out drawer-open-v3@corner3, 50 episodes of 400
# steps: planner on from 800000000 (validation) and from 900000000 (test), planner off (Model-Free) from 900000000
# (CELLS lists seed:planner cells to run instead); two at a time, one thread each.
: "${R:?set R to the stages folder of the reproduce run}" "${DATA:?set DATA}" "${W:?set W}" "${SCHED:?set SCHED}"
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1 PATH=$PWD/.venv/bin:$PATH
for s in ${SEEDS:-1000 1001 1002}; do
  ck=$R/train/flap/seed$s/run/checkpoints/last/pretrained_model out=$W/train/seed$s
  if [ ! -f $out/run/checkpoints/last/pretrained_model/model.safetensors ]; then  # a killed run restarts
    rm -rf $out; mkdir -p $out
    # the config's train_args, then lerobot_flap.reproduce.latent_stage_args (as the reproduce run's latent-only
    # methods get them: its VQ-VAE, 0 backbone steps, the checkpoint's latent steps), then the schedule
    lerobot-train --policy.type=flap --dataset.repo_id=local/mw_cams --dataset.root=$DATA --output_dir=$out/run \
     --policy.push_to_hub=false --seed=$s $(python -c "import json, sys; from pathlib import Path
from lerobot_flap.reproduce import latent_stage_args
args = json.load(open('configs/reproduce_viewpoints.json'))['train_args'] + latent_stage_args(Path(sys.argv[1]))
print(' '.join(args))" $ck) --policy.optimizer_lr_schedule=$SCHED > $out/log.txt 2>&1 || exit 1
  fi
  mkdir -p $W/eval
  for cell in ${CELLS:-800000000:true 900000000:true 900000000:false}; do  # episodes' seed:planner
    es=${cell%:*} planner=${cell#*:} e=$W/eval/seed${s}_$es; [ $planner = false ] && e=${e}_planner_off
    [ -f $e/eval_info.json ] && continue
    OMP_NUM_THREADS=1 lerobot-eval --policy.path=$out/run/checkpoints/last/pretrained_model --policy.use_planner=$planner \
     --env.type=flap_metaworld --env.task=drawer-open-v3 --env.camera=corner3 --env.image_size=48 --env.episode_length=400 \
     --eval.n_episodes=50 --eval.batch_size=10 --eval.use_async_envs=false --seed=$es --output_dir=$e > $e.log 2>&1 &
    [ $(jobs -r | wc -l) -ge 2 ] && wait -n
  done; wait
  for e in $W/eval/seed${s}_*/; do
    python3 -c "import json;print('$SCHED', '$(basename $e)', json.load(open('$e/eval_info.json'))['overall']['pc_success'])"
  done
done
