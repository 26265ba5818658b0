#!/bin/bash
# usage (from the repository root): R=<reproduce output>/stages O=<dir> JOBS="seed:K ..." [SEED=800000000] bash subgoals.sh
# lerobot-eval of each training seed's pre-trained checkpoint with --policy.planner.num_subgoals=K (the last one the
# goal image), planner on, held-out drawer-open-v3@corner3, 50 episodes of 400 steps from SEED (default 800000000:
# validation episodes no collection used), two evaluations side by side, one thread each
: "${R:?set R to the stages folder of the reproduce run}" "${O:?set O}" "${JOBS:?list seed:K cells}"
mkdir -p "$O"
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 PATH=$PWD/.venv/bin:$PATH
export R O SEED
one() { s=$1; k=$2; d=$O/s${s}_k$k; [ -f $d/eval_info.json ] && return
  lerobot-eval --policy.path=$R/train/flap/seed$s/run/checkpoints/last/pretrained_model --policy.use_planner=true \
   --policy.planner.num_subgoals=$k --env.type=flap_metaworld --env.task=drawer-open-v3 --env.camera=corner3 \
   --env.image_size=48 --env.episode_length=400 --eval.n_episodes=50 --eval.batch_size=10 --eval.use_async_envs=false \
   --seed=${SEED:-800000000} --output_dir=$d > $d.log 2>&1
  python3 -c "import json;print('s$s K$k', json.load(open('$d/eval_info.json'))['overall']['pc_success'])"; }
export -f one
printf "%s\n" $JOBS | tr ':' ' ' | xargs -P2 -L1 bash -c 'one $0 $1'
