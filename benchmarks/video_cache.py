"""Feature-cache build rate from a video dataset against the same frames stored as images (issue: any
LeRobotDataset). One toy dataset is written both ways at each source size; the same backbone encodes both.

Prints frames/s of each path and the video/image ratio (goal: at least 0.5), at 48 px from 48 px sources and
at 128 px from 256 px sources.

    .venv/bin/python benchmarks/video_cache.py [--frames 1200]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")

import torch  # noqa: E402
from lerobot.datasets.lerobot_dataset import LeRobotDataset  # noqa: E402

from lerobot_flap.data.toy import make_toy_dataset  # noqa: E402
from lerobot_flap.testing import make_small_policy  # noqa: E402


def cache_rate(root: Path, image_size: int) -> float:
    dataset = LeRobotDataset("local/bench", root=root)
    torch.manual_seed(0)
    policy, _, _ = make_small_policy(dataset, image_size=image_size)
    policy.num_updates.fill_(policy.config.backbone.steps)
    start = time.perf_counter()
    n = policy.feature_cache().num_frames
    return n / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=1200)
    args = parser.parse_args()
    lengths = (100,) * max(1, args.frames // 100)
    print(f"{'encoder px / source px':>22} | {'images frames/s':>15} | {'video frames/s':>14} | video/image")
    with tempfile.TemporaryDirectory() as tmp:
        for size, source in ((48, 48), (128, 256)):
            rates = {}
            for video in (False, True):
                root = Path(tmp) / f"{source}_{video}"
                make_toy_dataset(
                    root, repo_id="local/bench", episode_lengths=lengths, image_size=source, video=video
                )
                rates[video] = cache_rate(root, size)
            print(
                f"{f'{size} / {source}':>22} | {rates[False]:15.0f} | {rates[True]:14.0f} | "
                f"{rates[True] / rates[False]:.2f}x"
            )


if __name__ == "__main__":
    main()
