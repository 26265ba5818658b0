"""One lerobot-eval-like episode of a FLAP checkpoint, planner off, printing every 10th step the action, the
hand's offset from the puck, the gripper opening and the puck's distance to its goal. What showed where
push-v3 fails (rollout.txt). Usage (from the repository root):
    .venv/bin/python results/gradual_push/rollout.py CKPT push-v3 900000000
"""

import sys

import numpy as np
import torch
from lerobot.envs.utils import preprocess_observation
from lerobot.policies.factory import make_pre_post_processors

from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv
from lerobot_flap.inspection.episodes import load_flap

ckpt, task, seed = sys.argv[1], sys.argv[2], int(sys.argv[3])
policy, pre = load_flap(ckpt)
policy.config.use_planner = False
_, post = make_pre_post_processors(policy.config, pretrained_path=ckpt)
env = GoalMetaWorldEnv(task, "corner")
obs, _ = env.reset(seed=seed)
policy.reset()
for t in range(200):
    batched = {"pixels": {k: v[None] for k, v in obs["pixels"].items()}, "agent_pos": obs["agent_pos"][None]}
    batch = {**preprocess_observation(batched), "task": [task]}
    with torch.no_grad():
        action = post(policy.select_action(pre(batch)))[0].numpy()
    obs, _, terminated, _, _ = env.step(action)
    raw = env._raw_obs
    if t % 10 == 0 or terminated:
        puck_to_goal = np.linalg.norm(raw[4:6] - env._env._target_pos[:2])
        print(
            f"step {t:3d}  action {np.round(action, 2)}  hand - puck {np.round(raw[:3] - raw[4:7], 3)}"
            f"  gripper {raw[3]:.2f}  puck to goal {puck_to_goal:.3f}"
        )
    if terminated:
        break
