#!/bin/sh
# usage (from the repository root): R=<reproduce output>/stages DATA=<its dataset root> RERUN=<results/latent_rerun's
#        WORK>/constant OUT=<dir> [PLANNER=false] sh results/candidate_selection/run.sh [extra lerobot-flap-finetune flags]
# For each training seed, lerobot-flap-finetune chooses between two pre-trained checkpoints, the reproduce run's
# (--policy.path) and the latent stage rerun on its VQ-VAE (--candidates), by the first 10 exploring episodes of each,
# and fine-tunes the winner on: 50 online episodes in all, the reproduce config's fine-tuning flags
# (results/planning_value/ft.sh, --trust_region=100); then lerobot-eval on the 50 test episodes from seed 900000000.
# PLANNER=false: the same for Model-Free (the planner off, --policy.iql.awr_beta=1.0 as the config's Model-Free).
: "${R:?set R}" "${DATA:?set DATA}" "${RERUN:?set RERUN}" "${OUT:?set OUT}"
export R DATA OUT PLANNER
name=flap; [ "${PLANNER:-true}" = false ] && name=model_free && set -- --policy.iql.awr_beta=1.0 "$@"
for seed in 1000 1001 1002; do
  [ -f "$OUT/${name}_s$seed/eval/eval_info.json" ] && continue
  sh results/planning_value/ft.sh ${name}_s$seed $seed --trust_region=100 --select_episodes=10 \
   --candidates="[$RERUN/train/seed$seed/run/checkpoints/last/pretrained_model]" "$@" || exit 1
done
