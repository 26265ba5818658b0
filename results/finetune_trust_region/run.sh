#!/bin/sh
# usage (from the repository root): WORK=<dir> sh results/finetune_trust_region/run.sh
# Pre-trains configs/reproduce_viewpoints.json's training seeds 1002 and 1000 (held-out drawer-open-v3@corner3), then on
# seed 1002's checkpoint: the three probes (a few updates, then fine-tuning's in-run evaluation of 10 episodes) and
# the full fine-tunings (results/planning_value/ft.sh: 50 online episodes, then lerobot-eval on 50 test episodes from
# seed 900000000); the trust region on seed 1000's too. One job at a time.
: "${WORK:?set WORK to a scratch folder}"
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1
.venv/bin/lerobot-flap-reproduce --config_path=configs/reproduce_viewpoints.json --output_dir="$WORK/out" \
 '--seen_methods=[]' '--seeds=[1002,1000]' --finetune=false || exit 1
export R="$WORK/out/stages" OUT="$WORK/ft"
flags="--policy.path=$R/train/flap/seed1002/run/checkpoints/last/pretrained_model --policy.use_planner=true \
 --dataset.repo_id=local/mw_cams --dataset.root=$R/collect/data --env.type=flap_metaworld --env.task=drawer-open-v3 \
 --env.camera=corner3 --env.image_size=48 --env.episode_length=400 --seed=1002 --online_episodes=50 --n_envs=5 \
 --eval_every=25 --eval_episodes=10 --batch_size=128 --updates_per_step=0.5 --explore_std_scale=0.3 \
 --policy.device=cpu --policy.push_to_hub=false"
P=results/finetune_trust_region
.venv/bin/python $P/probe.py offline "$WORK/probe_s1002.json" $flags --output_dir="$WORK/probe1"
.venv/bin/python $P/probe.py rows "$WORK/probe_online_s1002.json" $flags --output_dir="$WORK/probe2"
.venv/bin/python $P/probe.py trust "$WORK/probe_trust_s1002.json" $flags --output_dir="$WORK/probe3"
sh results/planning_value/ft.sh flap_off1_s1002 1002 --offline_fraction=1.0       # offline frames only
sh results/planning_value/ft.sh flap_u005_s1002 1002 --updates_per_step=0.05 --eval_every=5  # a tenth of the updates
sh results/planning_value/ft.sh flap_tr100_s1002 1002 --trust_region=100
sh results/planning_value/ft.sh flap_tr1000_s1002 1002 --trust_region=1000
sh results/planning_value/ft.sh flap_tr100_s1000 1000 --trust_region=100
sh results/planning_value/ft.sh flap_tr100_e100_s1002 1002 --trust_region=100 --online_episodes=100
sh results/planning_value/ft.sh flap_warm25_s1002 1002 --actor_warmup_episodes=25  # a critic warm-up
sh results/planning_value/ft.sh flap_warm25_s1000 1000 --actor_warmup_episodes=25
