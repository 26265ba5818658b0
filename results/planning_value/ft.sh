#!/bin/sh
# usage: R=<reproduce output>/stages OUT=<dir> [PLANNER=false] [TASK=reach-v3 CAMERA=corner] [DATA=<dataset root>]
#        [CKPT=<checkpoint>] [EVAL=false] ft.sh NAME SEED [extra lerobot-flap-finetune flags]
# fine-tunes the reproduce run's pre-trained checkpoint of training seed SEED as its finetune/flap stage does
# (fine-tuning seed = SEED),
# then evaluates it with lerobot-eval on 50 episodes from seed 900000000; PLANNER=false: Model-Free (planner off in both);
# TASK, CAMERA: another pair than the held-out drawer-open-v3@corner3; DATA: the offline data, when the reproduce run
# reused one (--data_root) instead of collecting it into R/collect/data; CKPT: another pre-trained checkpoint than
# R's of training seed SEED (R is then unused unless DATA is unset); EVAL=false: no lerobot-eval after
name=$1; seed=$2; shift 2
: "${OUT:?set OUT}"
[ -n "$CKPT" ] || : "${R:?set R to the stages folder of the reproduce run, or CKPT}"
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1 PATH=$PWD/.venv/bin:$PATH
O=$OUT/$name P=${PLANNER:-true} T=${TASK:-drawer-open-v3} C=${CAMERA:-corner3} D=${DATA:-$R/collect/data}
K=${CKPT:-$R/train/flap/seed$seed/run/checkpoints/last/pretrained_model}
lerobot-flap-finetune --policy.path=$K --policy.use_planner=$P \
 --dataset.repo_id=local/mw_cams --dataset.root=$D --env.type=flap_metaworld --env.task=$T \
 --env.camera=$C --env.image_size=48 --env.episode_length=400 --seed=$seed --output_dir=$O --policy.push_to_hub=false \
 --online_episodes=50 --n_envs=5 --eval_every=25 --eval_episodes=10 --batch_size=128 --updates_per_step=0.5 \
 --explore_std_scale=0.3 --policy.device=cpu "$@" || exit 1
[ "${EVAL:-true}" = false ] && exit 0
lerobot-eval --policy.path=$O/checkpoints/last/pretrained_model --policy.use_planner=$P --env.type=flap_metaworld \
 --env.task=$T --env.camera=$C --env.image_size=48 --env.episode_length=400 --eval.n_episodes=50 \
 --eval.batch_size=10 --eval.use_async_envs=false --seed=900000000 --output_dir=$O/eval > $O/eval.log 2>&1
python3 -c "import json;d=json.load(open('$O/eval/eval_info.json'));print('$name', d['overall'])"
