"""Bridge conversion throughput in frames/s against a bare decode-and-resize loop over the same JPEGs, and
the projected time for the full release (about 60k trajectories, about 2M frames). Also timed alone:
LeRobot's per-episode statistics over the stored frames, which every ``save_episode`` computes.

    .venv/bin/python benchmarks/bridge_conversion.py [--trajs 40] [--length 40] [--image-size 256]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
from lerobot.datasets.compute_stats import compute_episode_stats

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from lerobot_flap.scripts.convert_bridge import ConvertBridgeConfig, convert  # noqa: E402
from tests.bridge_raw import write_traj  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--trajs", type=int, default=40)
    parser.add_argument("--length", type=int, default=40)
    parser.add_argument("--image-size", type=int, default=256)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        raw = Path(tmp) / "raw"
        group = raw / "toykitchen2" / "task" / "2022-01-01" / "raw" / "traj_group0"
        for i in range(args.trajs):
            write_traj(group / f"traj{i}", length=args.length, cameras=(0,), seed=i)
        # replace the flat test images by 640x480 camera-like JPEGs
        rng = np.random.default_rng(0)
        base = (rng.random((480, 640, 3)) * 255).astype(np.uint8)
        base = cv2.GaussianBlur(base, (0, 0), 3)
        jpgs = sorted(raw.glob("**/im_*.jpg"))
        for j, path in enumerate(jpgs):
            cv2.imwrite(str(path), np.roll(base, j, axis=1))
        frames = len(jpgs)

        start = time.perf_counter()
        for path in jpgs:
            img = cv2.imread(str(path), cv2.IMREAD_COLOR)
            cv2.cvtColor(cv2.resize(img, (args.image_size,) * 2, interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2RGB)
        bare = frames / (time.perf_counter() - start)

        rates = {}
        for procs in (1, 2):  # the same 2 cores: 2 threads in one process, or 1 thread in each of 2
            start = time.perf_counter()
            convert(ConvertBridgeConfig(raw_dir=raw, root=Path(tmp) / f"ds{procs}", image_size=args.image_size,
                                        num_processes=procs, num_workers=2 // procs))
            rates[procs] = frames / (time.perf_counter() - start)

        stored = Path(tmp) / "stored"
        stored.mkdir()
        for j, path in enumerate(jpgs[: args.length]):
            img = cv2.resize(cv2.imread(str(path)), (args.image_size,) * 2, interpolation=cv2.INTER_AREA)
            cv2.imwrite(str(stored / f"{j}.jpg"), img, [cv2.IMWRITE_JPEG_QUALITY, 95])
        feature = {"img": {"dtype": "image", "shape": (args.image_size, args.image_size, 3), "names": None}}
        paths = [str(stored / f"{j}.jpg") for j in range(args.length)]
        start = time.perf_counter()
        for _ in range(3):
            compute_episode_stats({"img": paths}, feature)
        stats = 3 * args.length / (time.perf_counter() - start)
    print(f"bare decode + resize loop (1 thread): {bare:7.1f} frames/s")
    for procs, rate in rates.items():
        print(f"lerobot-flap-convert-bridge, {procs} proc:  {rate:7.1f} frames/s = {bare / rate:4.2f}x slower than bare "
              f"(goal <= 1.5x)")
    print(f"LeRobot's episode stats alone:        {stats:7.1f} frames/s = {bare / stats:4.2f}x the bare loop's time")
    print(f"projected full Bridge release (2M frames, one camera): {2e6 / max(rates.values()) / 3600:.1f} h")


if __name__ == "__main__":
    main()
