"""lerobot-eval-like episodes of a tabletop task (seeds 900000000...), printing every 25 steps the drawer's
joint (0 closed, -0.16 open), the puck's distance to the region's centre, the hand (TCP) and the puck: what
showed where Tasks A and B fail (rollouts_tabletop_push.txt). Usage (repository root):
    .venv/bin/python results/tabletop_lift/rollout.py CKPT TASK EPISODES PLANNER [NUM_SUBGOALS [TIMEOUT]]
"""

import sys

import numpy as np
import torch
from lerobot.envs.utils import preprocess_observation
from lerobot.policies.factory import make_pre_post_processors

from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv
from lerobot_flap.inspection.episodes import load_flap

ckpt, task, episodes, planner = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4] == "true"
policy, pre = load_flap(ckpt)
policy.config.use_planner = planner
if len(sys.argv) > 5:
    policy.config.planner.num_subgoals = int(sys.argv[5])
if len(sys.argv) > 6:
    policy.config.planner.timeout = int(sys.argv[6])
print("planner", policy.config.planner)
_, post = make_pre_post_processors(policy.config, pretrained_path=ckpt)
env = GoalMetaWorldEnv(task, "corner")


def state(e) -> str:
    puck_to_region = np.linalg.norm(e.puck_pos[:2] - e.region_pos[:2])
    return f"drawer {e.drawer_q:.3f} puck-region {puck_to_region:.3f}"


for seed in range(900000000, 900000000 + episodes):
    obs, _ = env.reset(seed=seed)
    policy.reset()
    e = env._env
    print(f"seed {seed} start {state(e)}")
    for t in range(400):
        pixels = {k: v[None] for k, v in obs["pixels"].items()}
        batch = preprocess_observation({"pixels": pixels, "agent_pos": obs["agent_pos"][None]})
        batch["task"] = [task]
        with torch.no_grad():
            action = post(policy.select_action(pre(batch)))[0].numpy()
        obs, _, terminated, _, _ = env.step(action)
        if t % 25 == 0 or terminated:
            hand, puck = np.round(e.tcp_center, 2), np.round(e.puck_pos[:2], 2)
            print(f"  t {t:3d} {state(e)} hand {hand} puck {puck}", flush=True)
        if terminated:
            print("  SUCCESS")
            break
