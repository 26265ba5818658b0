"""Env steps/s with rendering: flap_metaworld at 48 px vs LeRobot's stock metaworld env (480 px), same task,
same process; its meshes drawn at the image's detail vs every triangle (``full_meshes``); a step followed by
render() (what lerobot-eval does for its videos) against a step alone; and the collector's throughput in
frames/s, one process against ``--num_processes`` (default: the cores).

    MUJOCO_GL=egl .venv/bin/python benchmarks/env_throughput.py [--steps 200] [--task drawer-open-v3]
        [--num_processes N]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import datasets  # noqa: E402
import numpy as np  # noqa: E402
from lerobot.envs.metaworld import MetaworldEnv  # noqa: E402

import lerobot_flap  # noqa: E402,F401
from lerobot_flap.collect import CollectConfig, collect  # noqa: E402
from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv  # noqa: E402


def _rate(env, steps: int, render: bool = False) -> float:
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    start = time.perf_counter()
    for _ in range(steps):
        env.step(rng.uniform(-1, 1, 4).astype(np.float32))
        if render:
            env.render()
    return steps / (time.perf_counter() - start)


def _collect_rate(root: Path, num_processes: int) -> tuple[int, float]:
    """Frames collected and frames/s."""
    cfg = CollectConfig(
        root=root,
        tasks=["drawer-open-v3", "push-v3"],
        cameras=["corner", "corner3"],
        episodes_per_pair=4,
        episode_length=150,
        num_processes=num_processes,
    )
    frames = len(cfg.tasks) * len(cfg.cameras) * cfg.episodes_per_pair * cfg.episode_length
    start = time.perf_counter()
    collect(cfg)
    return frames, frames / (time.perf_counter() - start)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--task", default="drawer-open-v3")
    parser.add_argument("--num_processes", type=int, default=os.cpu_count())
    args = parser.parse_args()
    datasets.disable_progress_bars()  # one bar per saved episode otherwise

    stock = MetaworldEnv(task=args.task, camera_name="corner2", obs_type="pixels_agent_pos")
    ours = GoalMetaWorldEnv(args.task, camera="corner2", image_size=48, episode_length=10**6)
    stock_rate = _rate(stock, args.steps // 4)
    ours_rate = _rate(ours, args.steps)
    ours_render_rate = _rate(ours, args.steps, render=True)
    full = GoalMetaWorldEnv(
        args.task, camera="corner2", image_size=48, episode_length=10**6, full_meshes=True
    )
    full_rate = _rate(full, args.steps)
    ours64 = GoalMetaWorldEnv(args.task, camera="corner2", image_size=64, episode_length=10**6)
    ours64_rate = _rate(ours64, args.steps)
    print(f"stock metaworld (480 px):  {stock_rate:7.1f} steps/s")
    print(
        f"flap_metaworld (48 px):    {ours_rate:7.1f} steps/s = {ours_rate / stock_rate:5.1f}x stock (goal "
        ">= 10x)"
    )
    print(
        f"  every mesh triangle:     {full_rate:7.1f} steps/s: simplified meshes = "
        f"{ours_rate / full_rate:4.2f}x (same states, the picture differs only at a few edge pixels)"
    )
    print(
        f"  + render() a step:       {ours_render_rate:7.1f} steps/s = "
        f"{ours_render_rate / ours_rate:5.2f}x a step alone (lerobot-eval's video frames; 1.0: the step's "
        "frame is reused)"
    )
    print(f"flap_metaworld (64 px):    {ours64_rate:7.1f} steps/s = {ours64_rate / stock_rate:5.1f}x stock")
    for env in (stock, ours, full, ours64):
        env.close()

    with tempfile.TemporaryDirectory() as tmp:
        frames, serial = _collect_rate(Path(tmp) / "serial", 1)
        _, parallel = _collect_rate(Path(tmp) / "parallel", args.num_processes)
    print(
        f"collector: {serial:7.1f} frames/s in one process, {parallel:7.1f} with --num_processes="
        f"{args.num_processes} = {parallel / serial:4.2f}x ({frames} frames of 48 px, env creation and "
        "dataset writing included)"
    )


if __name__ == "__main__":
    main()
