#!/bin/bash
# usage (from the repository root): DATA=<dataset root> O=<dir> bash results/latent_rerun/first_episodes.sh NAME:SEED:CHECKPOINT ...
# The first 10 exploring episodes of each checkpoint's fine-tuning (results/planning_value/ft.sh's flags, the trust
# region 100, --online_episodes=10, no lerobot-eval after); prints how often the fine-tuning reward fired and how
# many episodes the env counted solved.
: "${DATA:?set DATA}" "${O:?set O}"
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1 PATH=$PWD/.venv/bin:$PATH
mkdir -p "$O"
for job; do
  name=${job%%:*} rest=${job#*:}; seed=${rest%%:*} ckpt=${rest#*:} out=$O/$name
  [ -f $out/online_episodes.jsonl ] || lerobot-flap-finetune --policy.path=$ckpt --policy.use_planner=true \
   --dataset.repo_id=local/mw_cams --dataset.root=$DATA --env.type=flap_metaworld --env.task=drawer-open-v3 \
   --env.camera=corner3 --env.image_size=48 --env.episode_length=400 --seed=$seed --output_dir=$out \
   --policy.push_to_hub=false --online_episodes=10 --n_envs=5 --eval_every=25 --eval_episodes=10 --batch_size=128 \
   --updates_per_step=0.5 --explore_std_scale=0.3 --policy.device=cpu --trust_region=100 > $out.log 2>&1 || exit 1
  python3 -c "import json;rs=[json.loads(l) for l in open('$out/online_episodes.jsonl')]
print('$name', 'reward fired', sum(r['reward_fired'] for r in rs), 'solved', sum(r['success'] for r in rs), 'of', len(rs))"
done
