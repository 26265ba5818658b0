#!/bin/sh
# usage (from the repository root): WORK=<dir> sh results/finetune_fragility/run.sh
# Pre-trains configs/reproduce_viewpoints.json's seed 1002 once more (held-out drawer-open-v3@corner3; evaluated with
# the planner on and off, 50 episodes from seed 900000000), then fine-tunes that one checkpoint five ways, one after
# the other (results/planning_value/ft.sh: 50 online episodes, then lerobot-eval on the same 50 test episodes).
: "${WORK:?set WORK to a scratch folder}"
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1
.venv/bin/lerobot-flap-reproduce --config_path=configs/reproduce_viewpoints.json --output_dir="$WORK/out" \
 '--seen_methods=[]' '--seeds=[1002]' --finetune=false || exit 1
export R="$WORK/out/stages" OUT="$WORK/ft"
sh results/planning_value/ft.sh flap_s1002 1002                          # the config's fine-tuning flags
sh results/planning_value/ft.sh flap_x0_s1002 1002 --explore_std_scale=0 # explore with pi's mean
sh results/planning_value/ft.sh flap_lr1e4_s1002 1002 --lr=1e-4          # a third of the learning rate
sh results/planning_value/ft.sh flap_ema9999_s1002 1002 --policy.iql.actor_ema=0.9999  # a slow average of pi acts
PLANNER=false sh results/planning_value/ft.sh mf_b1_s1002 1002 --policy.iql.awr_beta=1.0  # Model-Free
