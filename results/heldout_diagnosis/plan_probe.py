"""Where the planner's subgoals for the held-out pair lie: for three evaluation episodes of
drawer-open-v3@corner3 (seeds 900000000..2), plan from the first observation to the goal image and print,
per subgoal, the nearest data frame (pair, step, L2) among every 5th frame of 12 episodes of the drawer
pairs, with V(previous subgoal, subgoal) (the value the planner's range penalty scores) and V(first
observation, goal).

    python results/heldout_diagnosis/plan_probe.py CKPT DATA_ROOT REPO_ID > plan_probe.txt
"""

import collections
import json
import sys

import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset

import lerobot_policy_flap  # noqa: F401  (registers the policy)
from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv
from lerobot_flap.inspection.episodes import load_flap

PAIRS = (
    "drawer-close-v3@corner3",
    "drawer-open-v3@corner",
    "drawer-open-v3@corner2",
    "drawer-open-v3@topview",
)


def image(x) -> torch.Tensor:
    return torch.as_tensor(x).permute(2, 0, 1).float()[None] / 255


@torch.no_grad()
def main(ckpt: str, root: str, repo_id: str) -> None:
    torch.set_num_threads(1)
    policy, _ = load_flap(ckpt)
    data = LeRobotDataset(repo_id, root=root)
    key, eps = policy.config.image_key, data.meta.episodes
    by_pair = collections.defaultdict(list)
    for line in open(f"{root}/meta/flap_episodes.jsonl"):
        r = json.loads(line)
        by_pair[f"{r['task']}@{r['camera']}"].append(r["episode_index"])
    labels, frames = [], []
    for pair in PAIRS:
        for e in by_pair.get(pair, [])[:12]:
            start, end = int(eps["dataset_from_index"][e]), int(eps["dataset_to_index"][e])
            for i in range(start, end, 5):
                frames.append(data[i][key].float())
                labels.append((pair, i - start))
    stacked = torch.stack(frames)
    z = torch.cat([policy.encode_mean(stacked[j : j + 512]) for j in range(0, len(stacked), 512)])
    env = GoalMetaWorldEnv("drawer-open-v3", "corner3")
    for seed in range(900_000_000, 900_000_003):
        obs, _ = env.reset(seed=seed)
        z0, zg = (
            policy.encode_mean(image(obs["pixels"]["image"])),
            policy.encode_mean(image(obs["pixels"]["goal"])),
        )
        policy.reset()
        plan = policy.plan(z0, zg)[0]
        starts = torch.cat([z0, plan[:-1]])
        for k, (start, subgoal) in enumerate(zip(starts, plan, strict=True)):
            d = (z - subgoal).norm(dim=1)
            j = int(d.argmin())
            value = float(policy.value(start[None], subgoal[None]))
            print(
                f"seed {seed} subgoal {k}: nearest {labels[j]} at {float(d[j]):.2f}, "
                f"V(prev, subgoal) {value:.1f}"
            )
        print(f"seed {seed}: V(first observation, goal) {float(policy.value(z0, zg)):.1f}")
    env.close()


if __name__ == "__main__":
    main(*sys.argv[1:4])
