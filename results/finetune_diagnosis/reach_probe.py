"""How often fine-tuning's cosine reward fires on offline relabeled goals, against pre-training's next-frame rule.

    python results/finetune_diagnosis/reach_probe.py CKPT DATA_ROOT REPO_ID > reach_probe.txt

mu_z of every frame of 24 random episodes; for each t, a goal uniform over t+1..T-1 (fine-tuning's offline
relabeling, leaving out its 10% of next-frame goals): the share with cos(mu_{t+1}, mu_g) >= threshold; and the
same for the frames of two different episodes at the same step (unrelated goals).
"""

import sys

import numpy as np
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from torch.nn.functional import cosine_similarity

import lerobot_policy_flap  # noqa: F401  (registers the policy)
from lerobot_flap.inspection.episodes import load_flap


@torch.no_grad()
def main(ckpt: str, root: str, repo_id: str) -> None:
    torch.set_num_threads(1)
    policy, _ = load_flap(ckpt)
    data = LeRobotDataset(repo_id, root=root)
    eps, key = data.meta.episodes, policy.config.image_key
    chosen = np.random.default_rng(0).choice(len(eps["dataset_from_index"]), 24, replace=False)
    g = torch.Generator().manual_seed(0)
    mus, cos_future = [], []
    for e in chosen:
        start, end = int(eps["dataset_from_index"][e]), int(eps["dataset_to_index"][e])
        mu = policy.encode_mean(torch.stack([data[i][key].float() for i in range(start, end)]))
        t = torch.arange(len(mu) - 1)
        n_future = len(mu) - 1 - t  # frames t+1 .. T-1
        goal = t + 1 + (torch.rand(len(t), generator=g) * n_future).long().clamp_max(n_future - 1)
        cos_future.append(cosine_similarity(mu[t + 1], mu[goal], dim=-1))
        mus.append(mu)
    cos_other = []
    for a, b in zip(mus, mus[1:] + mus[:1]):
        m = min(len(a), len(b))
        cos_other.append(cosine_similarity(a[:m], b[:m], dim=-1))
    cf, co = torch.cat(cos_future), torch.cat(cos_other)
    for th in (0.8, 0.9, 0.95, 0.99):
        print(f"threshold {th}: future goal reached {(cf >= th).float().mean():.3f}, "
              f"another episode's frame reached {(co >= th).float().mean():.3f}")
    q = torch.tensor([0.1, 0.5, 0.9])
    print("cos quantiles 10/50/90%: future goal", [round(x, 3) for x in torch.quantile(cf, q).tolist()],
          "another episode", [round(x, 3) for x in torch.quantile(co, q).tolist()])


if __name__ == "__main__":
    main(*sys.argv[1:4])
