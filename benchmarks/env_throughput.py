"""Env steps/s with rendering: flap_metaworld at 48 px vs LeRobot's stock metaworld env (480 px), same task,
same process, and the collector's throughput in frames/s.

    MUJOCO_GL=egl .venv/bin/python benchmarks/env_throughput.py [--steps 200] [--task drawer-open-v3]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
from lerobot.envs.metaworld import MetaworldEnv  # noqa: E402

import lerobot_flap  # noqa: E402,F401
from lerobot_flap.collect import CollectConfig, collect  # noqa: E402
from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv  # noqa: E402


def _rate(env, steps: int) -> float:
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    start = time.perf_counter()
    for _ in range(steps):
        env.step(rng.uniform(-1, 1, 4).astype(np.float32))
    return steps / (time.perf_counter() - start)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--task", default="drawer-open-v3")
    args = parser.parse_args()

    stock = MetaworldEnv(task=args.task, camera_name="corner2", obs_type="pixels_agent_pos")
    ours = GoalMetaWorldEnv(args.task, camera="corner2", image_size=48, episode_length=10**6)
    stock_rate = _rate(stock, args.steps // 4)
    ours_rate = _rate(ours, args.steps)
    ours64 = GoalMetaWorldEnv(args.task, camera="corner2", image_size=64, episode_length=10**6)
    ours64_rate = _rate(ours64, args.steps)
    print(f"stock metaworld (480 px):  {stock_rate:7.1f} steps/s")
    print(
        f"flap_metaworld (48 px):    {ours_rate:7.1f} steps/s = {ours_rate / stock_rate:5.1f}x stock (goal "
        ">= 10x)"
    )
    print(f"flap_metaworld (64 px):    {ours64_rate:7.1f} steps/s = {ours64_rate / stock_rate:5.1f}x stock")
    for env in (stock, ours, ours64):
        env.close()

    with tempfile.TemporaryDirectory() as tmp:
        cfg = CollectConfig(
            root=Path(tmp) / "d",
            tasks=["drawer-open-v3", "push-v3"],
            cameras=["corner", "corner3"],
            episodes_per_pair=2,
            episode_length=150,
        )
        start = time.perf_counter()
        collect(cfg)
        frames = 2 * 2 * 2 * 150
        print(
            f"collector: {frames / (time.perf_counter() - start):7.1f} frames/s "
            f"({frames} frames of 48 px, env creation and dataset writing included)"
        )


if __name__ == "__main__":
    main()
