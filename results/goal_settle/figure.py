"""Goal images at the expert's first success (--env.goal_settle_steps=0) and 20 steps on (the default), with
how far each state is inside its task's success region. Run from the repository root:
    MUJOCO_GL=egl .venv/bin/python results/goal_settle/figure.py
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv

TASKS = ["reach-v3", "push-v3", "drawer-open-v3", "button-press-v3", "tabletop-reach", "tabletop-push-puck"]
SEEDS = range(900_000_000, 900_000_010)


def distance(env: GoalMetaWorldEnv) -> float:
    """MetaWorld's obj_to_target (the tabletop: the TCP's or the puck's distance to its target)."""
    sim = env._env
    if env.task == "tabletop-reach":
        return float(np.linalg.norm(sim.tcp_center - sim.reach_target))
    if env.task == "tabletop-push-puck":
        return float(np.linalg.norm(sim.puck_pos[:2] - sim._target_pos[:2]))
    return float(sim.evaluate_state(sim._get_obs(), np.zeros(4))[1]["obj_to_target"])


fig, axes = plt.subplots(2, len(TASKS), figsize=(2.2 * len(TASKS), 4.8))
rows = []
for col, task in enumerate(TASKS):
    for row, settle in enumerate((0, 20)):
        env = GoalMetaWorldEnv(task, "corner", 96, goal_settle_steps=settle)
        env._ensure_env()
        images, dists = [], []
        for seed in SEEDS:
            images.append(env._render_goal(seed))
            dists.append(distance(env))
        env.close()
        rows.append((task, settle, np.mean(dists), np.max(dists)))
        axes[row, col].imshow(images[0])
        axes[row, col].set_title(
            f"{task}\n{'first success' if settle == 0 else '+20 steps'}: {100 * dists[0]:.1f} cm", fontsize=7
        )
        axes[row, col].axis("off")
fig.tight_layout()
fig.savefig("results/goal_settle/goal_images.png", dpi=110)
print("| task | goal state | distance to target, mean over 10 seeds | max |")
print("|---|---|---|---|")
for task, settle, mean, worst in rows:
    state = "first success" if settle == 0 else "20 steps on"
    print(f"| {task} | {state} | {100 * mean:.1f} cm | {100 * worst:.1f} cm |")
