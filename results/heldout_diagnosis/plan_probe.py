"""Where the planner's subgoals for the held-out pair lie: for three evaluation episodes of
drawer-open-v3@corner3 (seeds 900000000..2), plan from the first observation to the goal image and print,
per subgoal, the nearest data frame (pair, step, L2) among every 5th frame of 12 episodes of the drawer
pairs, with V(previous subgoal, subgoal) (the value the planner's range penalty scores) and V(first
observation, goal).

    python results/heldout_diagnosis/plan_probe.py CKPT DATA_ROOT REPO_ID > plan_probe.txt
"""

import sys

import torch
from probe import data_latents, images  # this folder's probe.py

import lerobot_policy_flap  # noqa: F401  (registers the policy)
from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv
from lerobot_flap.inspection.episodes import load_flap

PAIRS = (
    "drawer-close-v3@corner3",
    "drawer-open-v3@corner",
    "drawer-open-v3@corner2",
    "drawer-open-v3@topview",
)


@torch.no_grad()
def main(ckpt: str, root: str, repo_id: str) -> None:
    torch.set_num_threads(1)
    policy, _ = load_flap(ckpt)
    labels, z = data_latents(policy, root, repo_id, pairs=PAIRS, every=5)
    env = GoalMetaWorldEnv("drawer-open-v3", "corner3")
    for seed in range(900_000_000, 900_000_003):
        obs, _ = env.reset(seed=seed)
        z0, zg = policy.encode_mean(images([obs["pixels"]["image"], obs["pixels"]["goal"]])).split(1)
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
