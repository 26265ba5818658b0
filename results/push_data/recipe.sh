# Sourced by run.sh and variant.sh: results/push_data's lerobot-train flags (beside data, output, seed, steps
# and backbone stage) and its five seen pairs.
RECIPE=(--policy.type=flap --policy.push_to_hub=false --policy.device=cpu --batch_size=64 --log_freq=1000
    --num_workers=2 --policy.backbone.hidden_channels=32 --policy.affordance.dt=20 --policy.iql.discount=0.98
    --policy.planner.v_min=-20 --policy.planner.v_max=-5 --policy.use_state=true --policy.iql.actor_reads_mean=true)
SEEN_PAIRS="drawer-open-v3@corner drawer-close-v3@corner button-press-v3@corner push-v3@corner reach-v3@corner"
