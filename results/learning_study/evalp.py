import argparse

import numpy as np
import torch

from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv
from lerobot_flap.modeling_flap import FLAPPolicy

p = argparse.ArgumentParser(); p.add_argument("ckpt"); p.add_argument("--tasks", default="drawer-open-v3,button-press-v3,push-v3,reach-v3")
p.add_argument("--n", type=int, default=8); p.add_argument("--ep_len", type=int, default=400); p.add_argument("--camera", default="corner")
p.add_argument("--planner", action="store_true"); p.add_argument("--appearance", type=int, default=-1)
a = p.parse_args()
pol = FLAPPolicy.from_pretrained(a.ckpt); pol.config.use_planner = a.planner
tot = []
for task in a.tasks.split(","):
    env = GoalMetaWorldEnv(task, a.camera, 48, a.ep_len, appearance=a.appearance); steps = []
    for i in range(a.n):
        obs, _ = env.reset(seed=50_000 + i)
        goal = torch.from_numpy(obs["pixels"]["goal"]).permute(2, 0, 1)[None].float() / 255
        pol.reset()
        for t in range(a.ep_len):
            img = torch.from_numpy(obs["pixels"]["image"]).permute(2, 0, 1)[None].float() / 255
            act = pol.select_action({pol.config.image_key: img, "observation.images.goal": goal})[0].numpy()
            obs, r, term, trunc, info = env.step(act)
            if info["is_success"]: steps.append(t + 1); break
    env.close(); tot.append(len(steps) / a.n)
    print(f"EVAL {task}: {len(steps)}/{a.n} steps {steps}", flush=True)
print(f"EVAL mean {np.mean(tot):.2f}")
