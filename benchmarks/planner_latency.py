"""Planning latency of one plan (1024 samples, K = 4, 6 rounds), its FLOP count and the achieved FLOP/s as a
fraction of this process's dense-matmul peak, under the released code's cost and with subgoals snapped to the
data (`--policy.planner.snap`); and per-step select_action latency without planning.

    .venv/bin/python benchmarks/planner_latency.py [--device cpu|cuda] [--repeats 20]
"""

from __future__ import annotations

import argparse
import time

import torch
from lerobot.configs.types import FeatureType, PolicyFeature

import lerobot_flap  # noqa: F401
from lerobot_flap.configuration_flap import (
    GOAL_IMAGE_KEY,
    AffordanceConfig,
    EncoderConfig,
    FLAPConfig,
    IQLConfig,
)
from lerobot_flap.modeling_flap import FLAPPolicy


def _sync(device):
    if device == "cuda":
        torch.cuda.synchronize()


def _time(fn, device, repeats, inner=1):
    """Best time of one call over ``repeats`` timings of ``inner`` calls: the machine is shared, and the
    best case is what the code can do (the peak below is measured the same way)."""
    fn()
    _sync(device)
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(inner):
            fn()
        _sync(device)
        best = min(best, (time.perf_counter() - start) / inner)
    return best


def _mlp_flops(net: torch.nn.Sequential, rows: int, last_out: int | None = None) -> int:
    """Multiply-add FLOPs of an MLP on ``rows`` inputs; ``last_out``: outputs its last layer computes."""
    linears = [m for m in net if isinstance(m, torch.nn.Linear)]
    outs = [m.out_features for m in linears[:-1]] + [last_out or linears[-1].out_features]
    return sum(2 * rows * m.in_features * o for m, o in zip(linears, outs, strict=True))


def _policy(sizes: str, device: str) -> FLAPPolicy:
    if sizes == "released":
        cfg = FLAPConfig(
            device=device,
            encoder=EncoderConfig(latent_dim=64),
            iql=IQLConfig(hidden_dims=[256, 256]),
            affordance=AffordanceConfig(hidden_dims=[256, 256]),
        )
    else:
        cfg = FLAPConfig(device=device)
    cfg.input_features = {"observation.images.image": PolicyFeature(FeatureType.VISUAL, (3, 48, 48))}
    cfg.output_features = {"action": PolicyFeature(FeatureType.ACTION, (4,))}
    policy = FLAPPolicy(cfg).to(device).eval()
    policy.num_updates.fill_(cfg.backbone.steps + 1)
    return policy


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    dev = args.device

    a = torch.randn(4096, 256, device=dev)
    b = torch.randn(256, 256, device=dev)
    peak = 2 * 4096 * 256 * 256 / _time(lambda: a @ b, dev, 30, inner=20)
    print(
        f"device {dev}, threads {torch.get_num_threads()}; dense matmul (4096x256 @ 256x256): "
        f"{peak / 1e9:.1f} GFLOP/s"
    )

    for sizes in ("paper", "released"):
        policy = _policy(sizes, dev)
        cfg = policy.config.planner
        z_dim = policy.config.encoder.latent_dim
        z0, zg = torch.randn(1, z_dim, device=dev), torch.randn(1, z_dim, device=dev)
        rounds = 1 + len(cfg.noise_scales)
        n, k = cfg.num_samples, cfg.num_subgoals
        first = policy.value.net[0]  # chain(): each subgoal projected as a target (N K rows) and a source
        value_first = 2 * first.out_features * z_dim * (n * k + n * (k - 1) + 1)
        flops = (
            rounds
            * (
                _mlp_flops(policy.affordance.decoder, n * k, last_out=z_dim)  # rollout: the mean only
                + value_first
                + _mlp_flops(policy.value.net[1:], n * k)
            )
        )

        def plan(policy=policy, z0=z0, zg=zg):
            policy.reset()
            policy.plan(z0, zg)

        latency = _time(plan, dev, args.repeats)
        print(
            f"[{sizes} sizes: z {z_dim}, MLPs {policy.config.iql.hidden_dims}] one plan ({cfg.num_samples} "
            "samples, "
            f"K={cfg.num_subgoals}, {rounds} rounds): {latency * 1e3:.2f} ms, {flops / 1e6:.0f} MFLOP, "
            f"{flops / latency / 1e9:.1f} GFLOP/s = {flops / latency / peak:.2f} of the matmul peak"
        )
        cfg.cost = "released"  # one more V pass a round: V(z_K, z_g)
        released = _time(plan, dev, args.repeats)
        cfg.cost = "paper"
        print(f"  with --policy.planner.cost=released: {released * 1e3:.2f} ms, {released / latency:.2f}x")
        frames = torch.randint(policy.config.backbone.num_embeddings, policy.planner_frames.shape)
        policy.planner_frames.copy_(frames.to(policy.planner_frames))  # a checkpoint's kept frames
        policy.num_planner_frames.fill_(len(frames))
        for snap in ("plan", "steps"):  # the nearest of the kept frames: once, or at every rollout step
            cfg.snap = snap
            snapped = _time(plan, dev, args.repeats)
            print(
                f"  with --policy.planner.snap={snap} ({len(frames)} frames): {snapped * 1e3:.2f} ms, "
                f"{snapped / latency:.2f}x"
            )
        cfg.snap = "none"

        s = policy.config.image_size
        batch = {
            "observation.images.image": torch.rand(1, 3, s, s, device=dev),
            GOAL_IMAGE_KEY: torch.rand(1, 3, s, s, device=dev),
        }
        policy.config.use_planner = False
        with torch.inference_mode():
            step = _time(
                lambda policy=policy, batch=batch: policy.select_action(batch), dev, args.repeats, inner=5
            )
        print(f"[{sizes} sizes] select_action without planning: {step * 1e3:.2f} ms per step (goal < 5 ms)")


if __name__ == "__main__":
    main()
