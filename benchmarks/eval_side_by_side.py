"""``lerobot-eval`` on a small CPU machine: two evaluation cells one after the other with LeRobot's defaults
(a worker process per env, torch's threads) against the same two side by side, each on one thread with its
envs in its own process (what ``make demo`` and ``lerobot-flap-reproduce --evals_side_by_side`` do).

Builds its own tiny checkpoint first (a short collection and pre-training), so it needs nothing else. The two
cells are the held-out pair with the planner on and off; the success rates of both ways are printed too
(the same seeds, so they should agree).

    MUJOCO_GL=egl .venv/bin/python benchmarks/eval_side_by_side.py [--episodes 10] [--episode-length 150]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from tiny_checkpoint import tiny_checkpoint  # benchmarks/tiny_checkpoint.py

from lerobot_flap.utils import run_side_by_side

BIN = Path(sys.executable).parent


def eval_command(ckpt: Path, out: Path, planner: bool, args, async_envs: bool) -> list[str]:
    return [
        str(BIN / "lerobot-eval"),
        f"--policy.path={ckpt}",
        f"--policy.use_planner={str(planner).lower()}",
        "--policy.device=cpu",
        "--env.type=flap_metaworld",
        "--env.task=drawer-open-v3",
        "--env.camera=corner3",
        "--env.image_size=32",
        f"--env.episode_length={args.episode_length}",
        f"--eval.n_episodes={args.episodes}",
        f"--eval.batch_size={args.batch}",
        f"--eval.use_async_envs={str(async_envs).lower()}",
        f"--output_dir={out}",
        "--seed=900000000",
    ]


def success(out: Path) -> float:
    return json.loads((out / "eval_info.json").read_text())["overall"]["pc_success"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--episode-length", type=int, default=150)
    parser.add_argument("--batch", type=int, default=5)
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ["HF_HUB_OFFLINE"] = "1"
    with tempfile.TemporaryDirectory() as tmp:
        _, ckpt = tiny_checkpoint(Path(tmp), "--image_size=32")
        quiet = {"check": True, "capture_output": True}
        cells = {planner: Path(tmp) / f"planner_{planner}" for planner in (True, False)}

        t0 = time.perf_counter()
        for planner, out in cells.items():
            subprocess.run(eval_command(ckpt, out / "default", planner, args, async_envs=True), **quiet)
        one_after_other = time.perf_counter() - t0

        t0 = time.perf_counter()
        run_side_by_side(
            [
                (
                    eval_command(ckpt, out / "side", planner, args, async_envs=False),
                    Path(tmp) / f"{planner}.log",
                )
                for planner, out in cells.items()
            ],
            at_once=len(cells),
        )
        side_by_side = time.perf_counter() - t0

        print(
            f"two cells of {args.episodes} episodes x {args.episode_length} steps, "
            f"{os.cpu_count()} CPU cores:"
        )
        print(f"  one after the other, LeRobot's defaults (async envs): {one_after_other:.1f} s")
        print(f"  side by side, one thread each, sync envs:            {side_by_side:.1f} s")
        print(f"  speed-up: {one_after_other / side_by_side:.2f}x")
        for planner, out in cells.items():
            print(
                f"  planner {'on ' if planner else 'off'}: success {success(out / 'default'):.0f}% "
                f"(defaults) vs {success(out / 'side'):.0f}% (side by side)"
            )


if __name__ == "__main__":
    main()
