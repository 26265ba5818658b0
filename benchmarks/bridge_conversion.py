"""Bridge conversion throughput in frames/s (JPEG files) against a bare decode-and-resize loop over the same
JPEGs, with one camera and with three (Bridge's trajectories hold one to four), and the projected time for
the full release (about 60k trajectories, about 2M time steps). Also timed alone: LeRobot's own per-episode
image statistics over the stored frames, which the converter replaces by exact counts made while decoding.

    .venv/bin/python benchmarks/bridge_conversion.py [--trajs 40] [--length 40] [--image-size 256] [--repeats
    2]

Rates are the best of ``--repeats`` runs, the bare loop's and the converter's alternating (a shared machine).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import cv2
import datasets
import numpy as np
from lerobot.datasets.compute_stats import compute_episode_stats

from lerobot_flap.bridge import ConvertBridgeConfig, convert
from lerobot_flap.bridge.frames import decode
from lerobot_flap.bridge.synthetic import write_traj


def raw_tree(root: Path, trajs: int, length: int, cameras: tuple[int, ...]) -> list[Path]:
    """A raw tree of 640 x 480 camera-like JPEGs (blurred noise, shifted every frame); its JPEG files."""
    group = root / "toykitchen2" / "task" / "2022-01-01" / "raw" / "traj_group0"
    for i in range(trajs):
        write_traj(group / f"traj{i}", length=length, cameras=cameras, seed=i)
    base = cv2.GaussianBlur(
        (np.random.default_rng(0).random((480, 640, 3)) * 255).astype(np.uint8), (0, 0), 3
    )
    jpgs = sorted(root.glob("**/im_*.jpg"))
    for j, path in enumerate(jpgs):
        cv2.imwrite(str(path), np.roll(base, j, axis=1))
    return jpgs


def bare_loop(jpgs: list[Path], size: int) -> float:
    start = time.perf_counter()
    for path in jpgs:
        img = cv2.imread(str(path), cv2.IMREAD_COLOR)
        cv2.cvtColor(cv2.resize(img, (size, size), interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2RGB)
    return len(jpgs) / (time.perf_counter() - start)


def converter(raw: Path, root: Path, size: int, frames: int, procs: int = 1) -> float:
    start = time.perf_counter()
    convert(ConvertBridgeConfig(raw_dir=raw, root=root, image_size=size, num_processes=procs))
    return frames / (time.perf_counter() - start)


def lerobots_image_stats(jpgs: list[Path], tmp: Path, size: int, length: int) -> float:
    stored = tmp / "stored"
    stored.mkdir()
    for j, path in enumerate(jpgs[:length]):
        cv2.imwrite(str(stored / f"{j}.jpg"), decode(path, size), [cv2.IMWRITE_JPEG_QUALITY, 95])
    feature = {"img": {"dtype": "image", "shape": (size, size, 3), "names": None}}
    paths = [str(stored / f"{j}.jpg") for j in range(length)]
    start = time.perf_counter()
    for _ in range(3):
        compute_episode_stats({"img": paths}, feature)
    return 3 * length / (time.perf_counter() - start)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--trajs", type=int, default=40)
    parser.add_argument("--length", type=int, default=40)
    parser.add_argument("--image-size", type=int, default=256)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    datasets.disable_progress_bars()
    size = args.image_size
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        rows = []
        for cameras in ((0,), (0, 1, 2)):
            raw = tmp / f"raw{len(cameras)}"
            jpgs = raw_tree(raw, args.trajs, args.length, cameras)
            bare = rate = 0.0
            for r in range(args.repeats):
                bare = max(bare, bare_loop(jpgs, size))
                rate = max(rate, converter(raw, tmp / f"ds{len(cameras)}-{r}", size, len(jpgs)))
            rows.append((len(cameras), bare, rate))
        # one camera again: two processes, and LeRobot's own image statistics alone
        raw1, (_, bare1, _) = tmp / "raw1", rows[0]
        jpgs1 = sorted(raw1.glob("**/im_*.jpg"))
        two = converter(raw1, tmp / "ds1-2procs", size, len(jpgs1), procs=2)
        stats = lerobots_image_stats(jpgs1, tmp, size, args.length)
    print(f"{size} px, {args.trajs} trajectories of {args.length} steps, 640 x 480 JPEGs")
    for cams, bare, rate in rows:
        print(
            f"{cams} camera(s): bare decode + resize loop (1 thread) {bare:6.1f} frames/s; "
            f"lerobot-flap-convert-bridge {rate:6.1f} frames/s = {bare / rate:4.2f}x the bare loop's time "
            f"(goal <= 1.5x); full release (2M steps) {2e6 * cams / rate / 3600:.1f} h"
        )
    print(
        f"1 camera, --num_processes=2 on these 2 cores: {two:6.1f} frames/s ({bare1 / two:4.2f}x; adds the "
        "merge, pays only with more cores)"
    )
    print(
        f"LeRobot's own image stats (replaced): {stats:6.1f} frames/s alone = {bare1 / stats:4.2f}x the bare "
        "loop's time"
    )


if __name__ == "__main__":
    main()
