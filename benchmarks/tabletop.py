"""The tabletop scene (Tasks A, B, C): env steps/s with one camera at 48 and 64 px (and without rendering),
the collector's frames/s on tabletop behaviours, the scripted experts' success rates and episode lengths
per task, with and without action noise, and how often pulling the handle first opens the blocked drawer
(should be never).

    MUJOCO_GL=egl .venv/bin/python benchmarks/tabletop.py [--steps 500] [--episodes 20] [--noise 0.1]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from lerobot_flap.collect import CollectConfig, collect  # noqa: E402
from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv  # noqa: E402
from lerobot_flap.envs.tabletop import TABLETOP_TASKS, TabletopExpert, make_tabletop_env  # noqa: E402


def _steps_per_s(env, steps: int) -> float:
    env.reset(seed=0) if isinstance(env, GoalMetaWorldEnv) else (env.seed(0), env.reset())
    rng = np.random.default_rng(0)
    start = time.perf_counter()
    for _ in range(steps):
        env.step(rng.uniform(-1, 1, 4).astype(np.float32))
    return steps / (time.perf_counter() - start)


def _expert_stats(
    task: str,
    episodes: int,
    noise: float,
    stages=None,
    max_steps: int = 400,
    reached=lambda env, info: info["success"],
):
    env = make_tabletop_env(task)
    expert = TabletopExpert(env, stages)
    rng = np.random.default_rng(0)
    lengths = []
    for seed in range(episodes):
        env.seed(seed)
        env.reset()
        expert.reset()
        for t in range(max_steps):
            action = np.clip(expert.get_action() + rng.normal(0, noise, 4), -1, 1)
            if reached(env, env.step(action)[4]):
                lengths.append(t + 1)
                break
    env.close()
    return len(lengths), lengths


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=500)
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--noise", type=float, default=0.1)
    args = parser.parse_args()

    raw = make_tabletop_env("flap-task-a")
    print(f"tabletop, no rendering:        {_steps_per_s(raw, args.steps * 4):7.1f} steps/s")
    raw.close()
    for size in (48, 64):
        env = GoalMetaWorldEnv("flap-task-a", camera="corner2", image_size=size, episode_length=10**6)
        print(f"tabletop, one camera, {size} px:  {_steps_per_s(env, args.steps):7.1f} steps/s")
        env.close()

    with tempfile.TemporaryDirectory() as tmp:
        cfg = CollectConfig(
            root=Path(tmp) / "d",
            tasks=["tabletop-drawer-open", "tabletop-push-block"],
            cameras=["corner", "corner3"],
            episodes_per_pair=2,
            episode_length=150,
        )
        start = time.perf_counter()
        collect(cfg)
        print(
            f"collector, tabletop behaviours: {2 * 2 * 2 * 150 / (time.perf_counter() - start):7.1f} "
            "frames/s (48 px, env creation and dataset writing included)"
        )

    print(f"\nscripted experts over {args.episodes} seeded episodes (400-step budget):")
    for task in TABLETOP_TASKS:
        for noise in (0.0, args.noise):
            solved, lengths = _expert_stats(task, args.episodes, noise)
            length = (
                f"length mean {np.mean(lengths):5.1f}, max {max(lengths):3d}" if lengths else "no success"
            )
            print(f"  {task:22s} noise {noise:.2f}: {solved:3d}/{args.episodes} solved, {length}")
    deepest = []
    opened, _ = _expert_stats(
        "flap-task-c",
        args.episodes,
        0.0,
        stages=("drawer-open",),
        reached=lambda env, info: deepest.append(env.drawer_q) or env.done("drawer-open"),
    )
    print(
        f"  flap-task-c, pulling the handle first: the drawer opened in {opened}/{args.episodes} episodes "
        f"(at most {-min(deepest) * 100:.1f} cm out of {16} cm)"
    )


if __name__ == "__main__":
    main()
