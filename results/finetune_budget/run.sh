#!/bin/sh
# usage (from the repository root): R=<reproduce output>/stages FT=<the 50-episode runs> OUT=<dir> sh results/finetune_budget/run.sh
# Resumes the 50-episode fine-tunings of results/finetune_beta (FLAP at AWR beta 0.01, Model-Free at 1.0) to 100
# online episodes (--resume=true --online_episodes=100: the same run as an uninterrupted 100-episode one), then
# evaluates each with lerobot-eval on 50 episodes from seed 900000000 (results/planning_value/ft.sh).
# FT/<name> must hold the runs flap_b001_s<seed> and mf_b1_s<seed> (copies; their eval/ is moved to eval50/).
: "${R:?}" "${FT:?}" "${OUT:?}"
export R OUT
for s in 1000 1002 1001; do
 for run in flap_b001_s$s mf_b1_s$s; do
  [ -d "$OUT/$run" ] || { cp -r "$FT/$run" "$OUT/$run" && mv "$OUT/$run/eval" "$OUT/$run/eval50"; }
 done
 sh results/planning_value/ft.sh flap_b001_s$s $s --online_episodes=100 --resume=true --policy.iql.awr_beta=0.01
 PLANNER=false sh results/planning_value/ft.sh mf_b1_s$s $s --online_episodes=100 --resume=true --policy.iql.awr_beta=1.0
done
