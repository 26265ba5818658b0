#!/bin/sh
# usage (from the repository root): WORK=<dir> sh results/reproduce_trust_region/run.sh
# configs/reproduce_viewpoints.json (which sets --trust_region=100 for both fine-tunings) over training seeds
# 1000-1002, the held-out pair only: collect, pre-train, lerobot-eval (planner on and off), fine-tune FLAP and
# Model-Free for 50 online episodes, lerobot-eval again. Then Model-Free fine-tuned without the trust region
# (the config's flags before it), and seed 1002's FLAP fine-tuning for 200 online episodes. One job at a time.
: "${WORK:?set WORK to a scratch folder}"
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1
.venv/bin/lerobot-flap-reproduce --config_path=configs/reproduce_viewpoints.json --output_dir="$WORK/out" \
 '--seeds=[1000,1001,1002]' '--seen_methods=[]' || exit 1
export R="$WORK/out/stages" OUT="$WORK/ft"
for seed in 1000 1001 1002; do
  PLANNER=false sh results/planning_value/ft.sh mf_b1_s$seed $seed --policy.iql.awr_beta=1.0
done
sh results/planning_value/ft.sh flap_tr100_e200_s1002 1002 --trust_region=100 --online_episodes=200
