"""Where a checkpoint fails a tabletop behaviour (planner off, 400-step episodes, lerobot-eval's camera):

    takeover: the scripted expert acts for the first k steps, then the policy, on lerobot-eval's seeds
        (900000000...) and fixed hand start; an episode counts when the policy finishes the behaviour;
    starts: the policy from its training episodes' own starts instead (their seeds, objects and hand starts
        from the collection's box).

Usage (repository root):
    .venv/bin/python results/home_start/where.py CKPT TASK N takeover K1,K2,...
    .venv/bin/python results/home_start/where.py CKPT TASK N starts DATASET_ROOT
"""

import json
import sys
from pathlib import Path

import numpy as np
import torch
from lerobot.envs.utils import preprocess_observation
from lerobot.policies.factory import make_pre_post_processors

from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv
from lerobot_flap.envs.tabletop import HAND_INIT, TabletopLayout
from lerobot_flap.inspection.episodes import load_flap

ckpt, task, n, mode, arg = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4], sys.argv[5]
policy, pre = load_flap(ckpt)
policy.config.use_planner = False
_, post = make_pre_post_processors(policy.config, pretrained_path=ckpt)


def act(obs) -> np.ndarray:
    pixels = {k: v[None] for k, v in obs["pixels"].items()}
    batch = preprocess_observation({"pixels": pixels, "agent_pos": obs["agent_pos"][None]})
    batch["task"] = [task]
    with torch.no_grad():
        return post(policy.select_action(pre(batch)))[0].numpy()


def episode(env, seed: int, expert_steps: int = 0) -> bool:
    """Whether the policy, after the expert's first ``expert_steps``, finishes the behaviour."""
    obs, _ = env.reset(seed=seed)
    policy.reset()
    for t in range(400):
        obs, _, terminated, truncated, _ = env.step(env.expert_action() if t < expert_steps else act(obs))
        if terminated or truncated:
            return bool(terminated) and t >= expert_steps
    return False


if mode == "takeover":
    env = GoalMetaWorldEnv(task, "corner", image_size=policy.config.image_size, episode_length=400)
    for k in (int(k) for k in arg.split(",")):
        wins = sum(episode(env, seed, k) for seed in range(900000000, 900000000 + n))
        print(f"{task} expert for {k} steps, then the policy: {wins}/{n}", flush=True)
else:
    meta = Path(arg) / "meta"
    plan = json.loads((meta / "flap_collection_plan.json").read_text())
    layout = TabletopLayout(**{k: tuple(v) if isinstance(v, list) else v for k, v in plan["layout"].items()})
    records = (json.loads(line) for line in (meta / "flap_episodes.jsonl").read_text().splitlines())
    seeds = [r["seed"] for r in records if r["task"] == task][:n]
    env = GoalMetaWorldEnv(
        task, "corner", image_size=policy.config.image_size, episode_length=400, layout=layout
    )
    wins = 0
    for seed in seeds:
        won = episode(env, seed)
        start = env._env.hand_init_pos
        wins += won
        print(
            f"seed={seed} start={start.round(3).tolist()} from_home={np.linalg.norm(start - HAND_INIT):.3f} "
            f"success={won}",
            flush=True,
        )
    print(f"{task} from the training episodes' starts: {wins}/{len(seeds)}")
