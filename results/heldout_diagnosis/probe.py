"""Where a checkpoint puts the held-out pair's goal image in its latent space, and how near to it the
scripted expert's own success gets.

    python results/heldout_diagnosis/probe.py CKPT DATA_ROOT REPO_ID > probe.txt

1. Nearest neighbours: mu_z of every 10th frame of 12 episodes per (task, camera) pair of the data; for the
   goal image and the first observation of three evaluation episodes (seeds 900000000..2) of
   drawer-open-v3 at corner3 (held out) and at corner (seen), the five nearest frames (pair, step, L2).
2. The fine-tuning reward's view of success: the scripted expert from four evaluation seeds, run until the
   env counts success (where an episode ends); cos(mu_z(last frame), mu_z(goal)) against the fine-tuning
   threshold (0.95), with the L2 distance.
"""

import collections
import json
import sys

import numpy as np
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset

import lerobot_policy_flap  # noqa: F401  (registers the policy)
from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv
from lerobot_flap.inspection.episodes import load_flap

SEED = 900_000_000


def images(frames) -> torch.Tensor:
    return torch.as_tensor(np.stack(frames)).permute(0, 3, 1, 2).float() / 255


@torch.no_grad()
def data_latents(policy, root: str, repo_id: str, pairs=None, every: int = 10, per_pair: int = 12):
    """mu_z of every ``every``-th frame of the first ``per_pair`` episodes of each ``task@camera`` pair (all
    pairs of the data, or ``pairs``), with each frame's (pair, step) label."""
    data = LeRobotDataset(repo_id, root=root)
    key, eps = policy.config.image_key, data.meta.episodes
    by_pair = collections.defaultdict(list)
    for line in open(f"{root}/meta/flap_episodes.jsonl"):
        r = json.loads(line)
        by_pair[f"{r['task']}@{r['camera']}"].append(r["episode_index"])
    labels, frames = [], []
    for pair in pairs or sorted(by_pair):
        for e in by_pair.get(pair, [])[:per_pair]:
            start, end = int(eps["dataset_from_index"][e]), int(eps["dataset_to_index"][e])
            for i in range(start, end, every):
                frames.append(data[i][key].float())
                labels.append((pair, i - start))
    stacked = torch.stack(frames)
    return labels, torch.cat([policy.encode_mean(stacked[j : j + 512]) for j in range(0, len(stacked), 512)])


@torch.no_grad()
def main(ckpt: str, root: str, repo_id: str) -> None:
    torch.set_num_threads(1)
    policy, _ = load_flap(ckpt)
    labels, z = data_latents(policy, root, repo_id)
    n_pairs = len({pair for pair, _ in labels})
    print(f"1. nearest data frames (pair, step, L2) among {len(z)} frames of {n_pairs} pairs")
    for camera in ("corner3", "corner"):
        env = GoalMetaWorldEnv("drawer-open-v3", camera)
        for seed in range(SEED, SEED + 3):
            obs, _ = env.reset(seed=seed)
            for name in ("goal", "image"):
                d = (z - policy.encode_mean(images([obs["pixels"][name]]))).norm(dim=1)
                near = [(labels[k][0], labels[k][1], round(float(d[k]), 2)) for k in d.argsort()[:5]]
                what = "goal" if name == "goal" else "first obs"
                print(f"  drawer-open-v3@{camera} seed {seed} {what}: {near}")
        env.close()
    print("2. the expert until success: (steps, cos(mu_z(last), mu_z(goal)), L2)")
    pairs = [("drawer-open-v3", "corner"), ("reach-v3", "corner"), ("button-press-v3", "corner"),
             ("drawer-close-v3", "corner3"), ("drawer-open-v3", "corner3")]  # fmt: skip
    for task, camera in pairs:
        env, rows = GoalMetaWorldEnv(task, camera), []
        for seed in range(SEED, SEED + 4):
            obs, _ = env.reset(seed=seed)
            goal, last = obs["pixels"]["goal"], obs["pixels"]["image"]
            for step in range(1, 201):
                obs, _, solved, _, _ = env.step(env.expert_action())
                last = obs["pixels"]["image"]
                if solved:
                    break
            zl, zg = policy.encode_mean(images([last, goal]))
            cos = torch.nn.functional.cosine_similarity(zl, zg, dim=0)
            rows.append((step, round(float(cos), 3), round(float((zl - zg).norm()), 2)))
        print(f"  {task}@{camera}: {rows}")
        env.close()


if __name__ == "__main__":
    main(*sys.argv[1:4])
