#!/bin/bash
# usage (from the repository root): DATA=<dataset root> O=<dir> bash results/latent_rerun/first_episodes.sh NAME:SEED:CHECKPOINT ...
# The first 10 exploring episodes of each checkpoint's fine-tuning (results/planning_value/ft.sh with the trust region
# 100, stopped at --online_episodes=10, no lerobot-eval after); prints how often the fine-tuning reward fired and how
# many episodes the env counted solved.
: "${DATA:?set DATA}" "${O:?set O}"
for job; do
  name=${job%%:*} rest=${job#*:}; seed=${rest%%:*} ckpt=${rest#*:}
  [ -f $O/$name/online_episodes.jsonl ] || CKPT=$ckpt EVAL=false OUT=$O sh results/planning_value/ft.sh $name $seed \
   --trust_region=100 --online_episodes=10 > $O/$name.log 2>&1 || exit 1
  python3 -c "import json;rs=[json.loads(l) for l in open('$O/$name/online_episodes.jsonl')]
print('$name', 'reward fired', sum(r['reward_fired'] for r in rs), 'solved', sum(r['success'] for r in rs), 'of', len(rs))"
done
