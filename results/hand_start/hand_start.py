"""A single tabletop behaviour from the evaluation's hand start and from another one: the hand is first driven
to START (x,y,z; e.g. where the block push leaves it) with the gripper open, then the checkpoint acts, planner
off, on lerobot-eval's seeds (900000000...) for 400 steps in all. Usage (repository root):
    PYTHONUNBUFFERED=1 .venv/bin/python results/hand_start/hand_start.py CKPT TASK EPISODES [START]"""

import sys

import numpy as np
import torch
from lerobot.envs.utils import preprocess_observation
from lerobot.policies.factory import make_pre_post_processors

from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv
from lerobot_flap.inspection.episodes import load_flap

ckpt, task, episodes = sys.argv[1], sys.argv[2], int(sys.argv[3])
start = np.array([float(x) for x in sys.argv[4].split(",")]) if len(sys.argv) > 4 else None
policy, pre = load_flap(ckpt)
policy.config.use_planner = False
_, post = make_pre_post_processors(policy.config, pretrained_path=ckpt)
env = GoalMetaWorldEnv(task, "corner", episode_length=400)
wins = 0
for seed in range(900000000, 900000000 + episodes):
    obs, _ = env.reset(seed=seed)
    e, moved = env._env, 0
    while start is not None and moved < 40 and np.linalg.norm(e.tcp_center - start) > 0.01:
        obs, *_ = env.step(np.array([*np.clip((start - e.tcp_center) * 10, -1, 1), -1.0], np.float32))
        moved += 1
    policy.reset()
    for _ in range(400 - moved):
        pixels = {k: v[None] for k, v in obs["pixels"].items()}
        batch = preprocess_observation({"pixels": pixels, "agent_pos": obs["agent_pos"][None]})
        batch["task"] = [task]
        with torch.no_grad():
            action = post(policy.select_action(pre(batch)))[0].numpy()
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    wins += bool(terminated)
    print(f"seed {seed}: {moved} steps to the start, drawer {e.drawer_q:.3f}, success {terminated}")
print(f"{task} from {'the evaluation start' if start is None else start}: {wins}/{episodes}")
