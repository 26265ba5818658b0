#!/bin/sh
# usage (from the repository root): R=<reproduce output>/stages DATA=<its dataset root> WORK=<dir> sh results/latent_rerun/run.sh
# Everything in this study, one job at a time: the latent stage of each training seed once more at a constant and a
# cosine learning rate (rerun.sh), the planner's number of subgoals on the original checkpoints (subgoals.sh), the
# constant reruns fine-tuned as the config's fine-tuning stage does (trust region 100), the first 10 exploring
# episodes of the cosine reruns' fine-tuning, and the tables.
: "${R:?set R to the stages folder of the reproduce run}" "${DATA:?set DATA}" "${WORK:?set WORK}"
export R DATA
SCHED=constant W=$WORK/constant bash results/latent_rerun/rerun.sh || exit 1
SCHED=cosine W=$WORK/cosine CELLS="800000000:true 900000000:true" bash results/latent_rerun/rerun.sh || exit 1
JOBS="1000:4 1001:4 1002:4 1000:8 1001:8 1002:8 1000:6 1001:6 1002:6" O=$WORK/subgoals bash results/latent_rerun/subgoals.sh
for seed in 1000 1001 1002; do
  CKPT=$WORK/constant/train/seed$seed/run/checkpoints/last/pretrained_model OUT=$WORK/ft \
   sh results/planning_value/ft.sh flap_tr100_s$seed $seed --trust_region=100 || exit 1
done
mkdir -p $WORK/first_episodes && O=$WORK/first_episodes bash results/latent_rerun/first_episodes.sh \
 $(for seed in 1000 1001 1002; do echo cosine_s$seed:$seed:$WORK/cosine/train/seed$seed/run/checkpoints/last/pretrained_model; done)
.venv/bin/python results/latent_rerun/table.py --original $R --sweep $WORK/subgoals --rerun constant=$WORK/constant \
 --rerun cosine=$WORK/cosine --json $WORK/cells.json
