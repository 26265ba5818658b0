"""The planner's subgoals on a composite task's first EPISODES lerobot-eval starts under each value of one
planner field (F=v1,v2,...; by default each cost, `cost=paper,released`; `snap=none,plan,steps` for
results/planner_snap): how far each subgoal lies from the data (its nearest frame, in mu_z), which behaviour
that frame shows, and how near the plan comes to the task's first stage (the oracle's intermediate goal
image). K=8 in the environment plans 8 subgoals instead of the checkpoint's number. Usage:
    .venv/bin/python results/planner_cost/plans.py CKPT REPO_ID DATA_ROOT TASK EPISODES PER_BEHAVIOUR [F=...]
"""

import collections
import json
import os
import sys

import numpy as np
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv
from lerobot_flap.envs.tabletop import TASK_STAGES
from lerobot_flap.inspection.episodes import encode_episode, load_flap

ckpt, repo_id, root, task = sys.argv[1:5]
n_eps, per_beh = int(sys.argv[5]), int(sys.argv[6])
field, values = (sys.argv[7] if len(sys.argv) > 7 else "cost=paper,released").split("=")
policy, _ = load_flap(ckpt)
policy.config.planner.num_subgoals = int(os.environ.get("K", policy.config.planner.num_subgoals))
ds = LeRobotDataset(repo_id, root=root)
chosen, count = [], collections.Counter()
for m in map(json.loads, open(f"{root}/meta/flap_episodes.jsonl")):
    if count[m["task"]] < per_beh:
        chosen.append(m)
        count[m["task"]] += 1
refs, labels = [], []
for m in chosen:
    _, z, _ = encode_episode(policy, ds, m["episode_index"])
    refs.append(z[::2])
    labels += [m["task"].removeprefix("tabletop-")] * len(z[::2])
refs = torch.cat(refs)
print(f"{len(refs)} reference frames from {len(chosen)} episodes", flush=True)


def enc(img):
    x = torch.from_numpy(np.ascontiguousarray(img)).permute(2, 0, 1)[None].float() / 255
    with torch.no_grad():
        return policy.encoder(policy.backbone.features(x))[0]


def nearest(z):  # (K, Z) -> distances to the nearest reference frame, and its behaviour
    d = torch.cdist(z, refs)
    return d.min(1).values, [labels[i] for i in d.argmin(1).tolist()]


first = TASK_STAGES[task][0]
env = GoalMetaWorldEnv(task, "corner", episode_length=400)
stage = GoalMetaWorldEnv(f"tabletop-{first}", "corner")
stats = {value: collections.defaultdict(list) for value in values.split(",")}
for seed in range(900000000, 900000000 + n_eps):
    obs, _ = env.reset(seed=seed)
    stage_obs, _ = stage.reset(seed=env.episode_seed)
    images = obs["pixels"]["image"], obs["pixels"]["goal"], stage_obs["pixels"]["goal"]
    z0, zg, zi = (enc(image) for image in images)
    print(f"\nseed {seed}: |s - stage| {float((z0 - zi).norm()):.2f}, |s - g| {float((z0 - zg).norm()):.2f}")
    for value, s in stats.items():
        setattr(policy.config.planner, field, value)  # policy.planner.cfg is the same object
        policy.reset()
        with torch.no_grad():
            plan = policy.plan(z0, zg)[0]
            chain = torch.cat([z0, plan])
            values = policy.planner.value(chain[:-1], chain[1:])
        d, beh = nearest(plan[:-1])  # the planned subgoals (the last is the goal itself)
        to_stage = (plan[:-1] - zi).norm(dim=-1).min() / (z0 - zi).norm()
        s["data distance"].append(float(d.mean()))
        s["to stage"].append(float(to_stage))
        s["V(z_K-1, g)"].append(float(values[-1]))
        s["behaviours"] += beh
        print(
            f"  {value:8s} subgoals' data distance {', '.join(f'{x:.2f}' for x in d)} ({', '.join(beh)}); "
            f"nearest to the {first} stage {float(to_stage):.2f} of the start's distance; "
            f"V along the plan {', '.join(f'{float(v):.1f}' for v in values)}"
        )
env.close()
stage.close()
print(f"\nmeans over {n_eps} starts ({task}):")
for value, s in stats.items():
    print(
        f"  {value:8s} data distance {np.mean(s['data distance']):.2f}, nearest the stage "
        f"{np.mean(s['to stage']):.2f} of the start's distance, V(z_K-1, g) "
        f"{np.mean(s['V(z_K-1, g)']):.1f}; subgoals nearest {dict(collections.Counter(s['behaviours']))}"
    )
