#!/bin/bash
# usage (from the repository root): R=<reproduce output>/stages O=<dir> JOBS="seed:timeout ..." [SEED=900000000 TAG=_test] bash sweep.sh
# lerobot-eval of the pre-trained FLAP checkpoint of each training seed with --policy.planner.timeout=T, planner on,
# held-out drawer-open-v3@corner3, 50 episodes of 400 steps from SEED (default 800000000: validation episodes the
# collection never used), two evaluations side by side, one thread each; prints each cell's success
: "${R:?set R to the stages folder of the reproduce run}" "${O:?set O}" "${JOBS:?list seed:timeout cells}"
mkdir -p "$O"
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 PATH=$PWD/.venv/bin:$PATH
export R O TAG="${TAG:-}"
one() { s=$1; t=$2; d=$O/s${s}_t$t$TAG; [ -f $d/eval_info.json ] && return
  lerobot-eval --policy.path=$R/train/flap/seed$s/run/checkpoints/last/pretrained_model --policy.use_planner=true \
   --policy.planner.timeout=$t --env.type=flap_metaworld --env.task=drawer-open-v3 --env.camera=corner3 --env.image_size=48 \
   --env.episode_length=400 --eval.n_episodes=50 --eval.batch_size=10 --eval.use_async_envs=false --seed=${SEED:-800000000} \
   --output_dir=$d > $d.log 2>&1
  python3 -c "import json;print('s$s t$t$TAG', json.load(open('$d/eval_info.json'))['overall']['pc_success'])"; }
export -f one; export SEED
printf "%s\n" $JOBS | tr ':' ' ' | xargs -P2 -L1 bash -c 'one $0 $1'
