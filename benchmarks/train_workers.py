"""``lerobot-train --num_workers``: FLAP's latent stage, in LeRobot's own training loop, with and without
DataLoader workers.

After the switch FLAP's frames are image-free (an index, the action and the state), so a batch costs the
main process well under a millisecond; on a machine with few cores the workers then only compete with
torch's threads for the CPU. This runs the real ``lerobot-train`` console script on a toy video dataset once
per ``--num_workers`` value and prints, for each, the latent stage's steps/s (from the timestamps of
LeRobot's log lines after the switch) as a ratio to the first value's, and the whole run's wall time.

    .venv/bin/python benchmarks/train_workers.py [--workers 0 2] [--latent-steps 4000] [--frames 3000]
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from datetime import datetime
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")

from lerobot_flap.data.feature_cache import CACHE_DIR_ENV  # noqa: E402
from lerobot_flap.data.toy import make_toy_dataset  # noqa: E402

LOG_LINE = re.compile(r"INFO (\d{4}-\d\d-\d\d \d\d:\d\d:\d\d) \S+ step:(\d+)K ")
BACKBONE_STEPS, LOG_EVERY = 500, 1000


def latent_steps_per_s(log: str) -> float:
    """Steps/s between the first and the last of LeRobot's log lines that fall in the latent stage."""
    points = [
        (int(k) * 1000, datetime.strptime(stamp, "%Y-%m-%d %H:%M:%S"))
        for stamp, k in LOG_LINE.findall(log)
        if int(k) * 1000 > BACKBONE_STEPS
    ]
    if len(points) < 2:
        raise RuntimeError(f"need two log lines past the backbone stage, found {len(points)}:\n{log[-2000:]}")
    (s0, t0), (s1, t1) = points[0], points[-1]
    return (s1 - s0) / (t1 - t0).total_seconds()


def run(root: Path, out: Path, workers: int, steps: int) -> tuple[float, float]:
    cmd = [
        str(Path(sys.executable).with_name("lerobot-train")),
        "--policy.type=flap",
        "--dataset.repo_id=local/bench",
        f"--dataset.root={root}",
        f"--output_dir={out}",
        "--policy.push_to_hub=false",
        "--policy.device=cpu",
        f"--steps={steps}",
        "--batch_size=64",
        f"--save_freq={steps}",
        f"--log_freq={LOG_EVERY}",
        f"--num_workers={workers}",
        f"--policy.backbone.steps={BACKBONE_STEPS}",
        "--policy.backbone.hidden_channels=32",
        "--policy.use_state=true",
    ]
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode:
        raise RuntimeError(f"lerobot-train failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    return latent_steps_per_s(proc.stdout + proc.stderr), wall


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--workers", type=int, nargs="+", default=[0, 2])
    parser.add_argument("--latent-steps", type=int, default=4000, help="at least 2500: two log lines to time")
    parser.add_argument("--frames", type=int, default=3000)
    args = parser.parse_args()
    if args.latent_steps < 2500:
        parser.error("--latent-steps must be at least 2500 (two of LeRobot's log lines to time)")

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "bench"
        lengths = [100] * (args.frames // 100)
        make_toy_dataset(root, repo_id="local/bench", episode_lengths=lengths, image_size=48, video=True)
        print(
            f"lerobot-train, {args.frames} video frames of 48 px, batch 64, backbone width 32, "
            f"{BACKBONE_STEPS} backbone + {args.latent_steps} latent steps, {os.cpu_count()} CPUs"
        )
        base = None
        for workers in args.workers:
            os.environ[CACHE_DIR_ENV] = str(Path(tmp) / f"cache{workers}")
            rate, wall = run(root, Path(tmp) / f"run{workers}", workers, BACKBONE_STEPS + args.latent_steps)
            base = base or rate
            print(
                f"--num_workers={workers}: latent stage {rate:6.1f} steps/s = {rate / base:4.2f}x "
                f"--num_workers={args.workers[0]}'s; whole run {wall:6.1f} s"
            )


if __name__ == "__main__":
    main()
