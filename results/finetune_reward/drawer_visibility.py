"""How much of a 48 px image does drawer-open-v3's success change? For each camera: the goal state (the expert
until success and ``goal_settle_steps`` on, as the env renders goal images), and the same state with the
drawer slid shut (joint ``goal_slidey`` back to its reset value, the arm where it is). Prints the share of
pixels that differ by more than 10% of the range, and writes the pairs and their difference as a figure.

    python results/finetune_reward/drawer_visibility.py [--seeds 1000 1001 ...] [--figure PNG]
"""

import argparse

import mujoco
import numpy as np

from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv

CAMERAS = (("corner3", 48), ("corner", 48), ("corner2", 48), ("topview", 48), ("corner3", 96))


def open_and_shut(env: GoalMetaWorldEnv, seed: int) -> tuple[np.ndarray, np.ndarray]:
    obs = env._reset_to(seed)
    inner = env._env
    joint = inner.model.joint("goal_slidey")
    shut = float(inner.data.qpos[joint.qposadr[0]])
    for _ in range(env.max_expert_steps):
        obs, *_, info = inner.step(env.expert_action(obs))
        if info["success"]:
            break
    for _ in range(env.goal_settle_steps):
        obs, *_, info = inner.step(env.expert_action(obs))
    opened = env._draw()
    inner.data.qpos[joint.qposadr[0]] = shut
    mujoco.mj_forward(inner.model, inner.data)
    return opened, env._draw()


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(1000, 1010)))
    parser.add_argument("--figure")
    args = parser.parse_args()
    pairs = {}
    for camera, size in CAMERAS:
        env = GoalMetaWorldEnv(task="drawer-open-v3", camera=camera, image_size=size)
        shares = []
        for seed in args.seeds:
            opened, shut = open_and_shut(env, seed)
            diff = np.abs(opened.astype(float) - shut.astype(float)).max(-1) / 255
            shares.append((diff > 0.1).mean())
            pairs.setdefault((camera, size), (opened, shut, diff))
        env.close()
        print(
            f"{camera} at {size} px: {100 * np.mean(shares):.1f}% of pixels change between the drawer open "
            f"(success) and shut (min {100 * min(shares):.1f}%, max {100 * max(shares):.1f}%)"
        )
    if args.figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(3, len(pairs), figsize=(2.2 * len(pairs), 6.6))
        for col, ((camera, size), images) in enumerate(pairs.items()):
            for row, (image, label) in enumerate(
                zip(images, ("open (goal)", "shut", "|difference|"), strict=True)
            ):
                ax = axes[row, col]
                ax.imshow(image, cmap="gray" if row == 2 else None)
                ax.set_xticks([]), ax.set_yticks([])
                ax.set_title(f"{camera} {size}px: {label}" if row == 0 else label, fontsize=8)
        fig.tight_layout()
        fig.savefig(args.figure, dpi=120)
        print(f"wrote {args.figure}")


if __name__ == "__main__":
    main()
