"""Where a composite tabletop task fails: per episode, the step at which each stage first holds, with the
checkpoint acting through the planner (MODE planner), planner off (off), or given the first stage's own goal
image until that stage holds (oracle), on lerobot-eval's seeds (900000000...), 400 steps. Usage:
    PYTHONUNBUFFERED=1 .venv/bin/python results/hand_start/stages.py CKPT TASK EPISODES MODE"""

import sys

import numpy as np
import torch
from lerobot.envs.utils import preprocess_observation
from lerobot.policies.factory import make_pre_post_processors

from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv
from lerobot_flap.envs.tabletop import TASK_STAGES
from lerobot_flap.inspection.episodes import load_flap

ckpt, task, episodes, mode = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
policy, pre = load_flap(ckpt)
policy.config.use_planner = mode == "planner"
_, post = make_pre_post_processors(policy.config, pretrained_path=ckpt)
stages = TASK_STAGES[task]
env = GoalMetaWorldEnv(task, "corner", episode_length=400)
first = GoalMetaWorldEnv(f"tabletop-{stages[0]}", "corner")
counts = np.zeros(len(stages), int)
for seed in range(900000000, 900000000 + episodes):
    obs, _ = env.reset(seed=seed)
    subgoal = first.reset(seed=env.episode_seed)[0]["pixels"]["goal"]  # the first stage's goal image
    policy.reset()
    e, done_at = env._env, [None] * len(stages)
    for t in range(400):
        goal = subgoal if mode == "oracle" and done_at[0] is None else obs["pixels"]["goal"]
        pixels = {"image": obs["pixels"]["image"][None], "goal": goal[None]}
        batch = preprocess_observation({"pixels": pixels, "agent_pos": obs["agent_pos"][None]})
        batch["task"] = [task]
        with torch.no_grad():
            action = post(policy.select_action(pre(batch)))[0].numpy()
        obs, _, terminated, truncated, _ = env.step(action)
        done_at = [t if d is None and e.done(b) else d for d, b in zip(done_at, stages, strict=True)]
        if terminated or truncated:
            break
    counts += [d is not None for d in done_at]
    held = ", ".join(f"{b} first at {d}" for b, d in zip(stages, done_at, strict=True))
    print(f"{mode} seed {seed}: {held}; success {terminated}")
print(f"{task} ({mode}): episodes where each stage held: {dict(zip(stages, counts.tolist(), strict=True))}")
