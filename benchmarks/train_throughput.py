"""Training throughput of FLAP on this machine, stage by stage (issue: FLAP as an installable LeRobot policy).

Prints: backbone-stage steps/s, feature-cache build frames/s (and reading the copy kept on disk, as a ratio
to building), latent (RL/VIB/affordance) stage steps/s,
and the samples/s LeRobot's DataLoader delivers, as a ratio to what the latent stage consumes, both for
LeRobot's own frames (images decoded) and for FLAP's image-free frames after the switch.

    .venv/bin/python benchmarks/train_throughput.py [--frames 6000] [--batch 128] [--sizes released|paper]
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
from lerobot.policies.factory import make_policy, make_pre_post_processors  # noqa: E402

import lerobot_flap  # noqa: E402,F401
from lerobot_flap.configuration_flap import EncoderConfig, FLAPConfig, IQLConfig  # noqa: E402
from lerobot_flap.data.feature_cache import CACHE_DIR_ENV  # noqa: E402
from lerobot_flap.data.loader import FLAPTrainingFrames  # noqa: E402
from lerobot_flap.data.toy import make_toy_dataset  # noqa: E402
from lerobot_flap.testing import train_step  # noqa: E402


def _config(sizes: str, device: str) -> FLAPConfig:
    if sizes == "released":  # the authors' released code: z 64, Q/V/pi [256, 256]
        return FLAPConfig(
            device=device,
            encoder=EncoderConfig(latent_dim=64, vib_alpha=0.1),
            iql=IQLConfig(hidden_dims=[256, 256]),
        )
    return FLAPConfig(device=device)


def _batches(dataset, batch: int, workers: int):
    loader = torch.utils.data.DataLoader(
        dataset,
        batch_size=batch,
        shuffle=True,
        num_workers=workers,
        drop_last=True,
        persistent_workers=workers > 0,
        multiprocessing_context="spawn" if workers else None,
    )
    while True:
        yield from loader


def _loader_rate(dataset, batch: int, workers: int, n: int = 40) -> float:
    it = _batches(dataset, batch, workers)
    for _ in range(3 * max(1, workers)):  # let every (spawned) worker start and fill its queue
        next(it)
    start = time.perf_counter()
    for _ in range(n):
        next(it)
    return n * batch / (time.perf_counter() - start)


def _steps_per_s(policy, pre, optimizer, batch_iter, n: int, dataset) -> float:
    def step():
        train_step(policy, pre, optimizer, next(batch_iter), dataset.meta.camera_keys)

    step()  # warm-up
    if policy.config.device == "cuda":
        torch.cuda.synchronize()
    start = time.perf_counter()
    for _ in range(n):
        step()
    if policy.config.device == "cuda":
        torch.cuda.synchronize()
    return n / (time.perf_counter() - start)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=6000)
    parser.add_argument("--batch", type=int, default=128)
    parser.add_argument("--sizes", choices=["released", "paper"], default="released")
    parser.add_argument("--backbone-steps", type=int, default=3)
    parser.add_argument("--latent-steps", type=int, default=200)
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "bench"
        os.environ[CACHE_DIR_ENV] = str(Path(tmp) / "feature_cache")
        n_eps = max(1, args.frames // 100)
        make_toy_dataset(root, repo_id="local/bench", episode_lengths=[100] * n_eps, image_size=48)
        dataset = LeRobotDataset("local/bench", root=root, return_uint8=True)
        cfg = _config(args.sizes, args.device)
        cfg.backbone.steps = args.backbone_steps + 1
        policy = make_policy(cfg, ds_meta=dataset.meta)
        pre, _ = make_pre_post_processors(cfg, dataset_stats=dataset.meta.stats)
        optimizer = cfg.get_optimizer_preset().build(policy.get_optim_params())
        frames = FLAPTrainingFrames(dataset)
        threads = torch.get_num_threads()
        print(
            f"device {args.device}, torch threads {threads}, {dataset.num_frames} frames of 48 px, "
            f"batch {args.batch}, sizes: {args.sizes}"
        )

        bb = _steps_per_s(
            policy, pre, optimizer, _batches(frames, args.batch, 0), args.backbone_steps, dataset
        )
        print(f"backbone stage:      {bb:8.2f} steps/s  ({1 / bb:.2f} s/step)")

        policy.num_updates.fill_(cfg.backbone.steps)
        start = time.perf_counter()
        policy.feature_cache()  # also switches `frames` to image-free batches
        build_s = time.perf_counter() - start
        print(f"feature cache build: {dataset.num_frames / build_s:8.0f} frames/s")
        policy._cache = None  # what fine-tuning or a second latent stage on this backbone does
        start = time.perf_counter()
        policy.feature_cache()
        read_s = time.perf_counter() - start
        rate = dataset.num_frames / read_s
        print(f"feature cache read:  {rate:8.0f} frames/s  ({build_s / read_s:.0f}x building)")

        rl = _steps_per_s(policy, pre, optimizer, _batches(frames, args.batch, 0), args.latent_steps, dataset)
        consumed = rl * args.batch
        print(f"latent stage:        {rl:8.1f} steps/s  (goal >= 50; consumes {consumed:.0f} samples/s)")

        frames._images_needed.value = 1
        for workers in (0, 2):
            lerobot_rate = _loader_rate(dataset, args.batch, workers)
            print(
                f"LeRobot frames, {workers} workers: {lerobot_rate:8.0f} samples/s = "
                f"{lerobot_rate / consumed:5.2f}x the latent stage's consumption"
            )
        frames._images_needed.value = 0
        for workers in (0, 2):
            cheap = _loader_rate(frames, args.batch, workers)
            print(
                f"FLAP image-free frames, {workers} workers: {cheap:8.0f} samples/s = "
                f"{cheap / consumed:5.2f}x the consumption (goal >= 3x)"
            )


if __name__ == "__main__":
    main()
