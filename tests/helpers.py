"""Shared helpers: tiny configs and an in-process copy of lerobot-train's update loop."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import torch

import lerobot_flap  # noqa: F401  (registers "flap")
from lerobot_flap.configuration_flap import (
    AffordanceConfig,
    BackboneConfig,
    EncoderConfig,
    FLAPConfig,
    IQLConfig,
)
from lerobot_flap.data.toy import make_toy_dataset

TOY_REPO = "local/flap_toy"
VENV_BIN = Path(sys.executable).parent
SMALL_CLI = [
    "--policy.device=cpu",
    "--policy.push_to_hub=false",
    "--policy.backbone.hidden_channels=16",
    "--policy.backbone.residual_channels=16",
    "--policy.backbone.num_residual_layers=1",
    "--policy.encoder.latent_dim=16",
    "--policy.iql.hidden_dims=[32,32]",
    "--policy.affordance.hidden_dims=[32,32]",
    "--policy.affordance.dt=15",
    "--num_workers=0",
    "--batch_size=16",
]

__all__ = ["TOY_REPO", "make_toy_dataset", "small_config", "make_small_policy", "train", "run_cli", "SMALL_CLI"]


def small_config(**overrides) -> FLAPConfig:
    kwargs = dict(
        device="cpu",
        push_to_hub=False,
        backbone=BackboneConfig(hidden_channels=16, residual_channels=16, num_residual_layers=1, steps=20),
        encoder=EncoderConfig(latent_dim=16, hidden_dims=[64, 64]),
        iql=IQLConfig(hidden_dims=[64, 64]),
        affordance=AffordanceConfig(hidden_dims=[64, 64], dt=15),
    )
    kwargs.update(overrides)
    return FLAPConfig(**kwargs)


def make_small_policy(dataset, **overrides):
    from lerobot.policies.factory import make_policy, make_pre_post_processors

    cfg = small_config(**overrides)
    policy = make_policy(cfg, ds_meta=dataset.meta)
    pre, post = make_pre_post_processors(cfg, dataset_stats=dataset.meta.stats)
    return policy, pre, post


def train(policy, pre, dataset, steps: int, batch_size: int = 32, seed: int = 0, lr: float | None = None):
    """lerobot-train's inner loop (preprocess, forward, backward, step, update); returns the info dicts."""
    from lerobot.datasets import EpisodeAwareSampler

    torch.manual_seed(seed)
    optimizer = policy.config.get_optimizer_preset().build(policy.get_optim_params())
    if lr is not None:
        for group in optimizer.param_groups:
            group["lr"] = lr
    sampler = EpisodeAwareSampler(
        dataset.meta.episodes["dataset_from_index"],
        dataset.meta.episodes["dataset_to_index"],
        drop_n_last_frames=policy.config.drop_n_last_frames,
        shuffle=True,
        seed=seed,
    )
    loader = torch.utils.data.DataLoader(dataset, batch_size=batch_size, sampler=sampler)
    infos, it = [], iter(loader)
    for _ in range(steps):
        try:
            batch = next(it)
        except StopIteration:
            it = iter(loader)
            batch = next(it)
        loss, info = train_step(policy, pre, optimizer, batch, dataset.meta.camera_keys)
        infos.append(info | {"loss": loss.item()})
    return infos


def train_step(policy, pre, optimizer, batch: dict, camera_keys) -> tuple[torch.Tensor, dict]:
    """One of lerobot-train's updates: uint8 frames to [0, 1], preprocess, forward, backward, step, update."""
    for key in camera_keys:
        if key in batch and batch[key].dtype == torch.uint8:
            batch[key] = batch[key].float() / 255.0
    loss, info = policy.forward(pre(batch))
    optimizer.zero_grad()
    loss.backward()
    optimizer.step()
    policy.update()
    return loss, info


def run_cli(args: list[str], timeout: int = 600, cwd: str | None = None,
            env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """Run one of the venv's console scripts (``lerobot-train``, ...) in a subprocess (offline; ``env`` adds
    environment variables)."""
    env = dict(os.environ, MUJOCO_GL="egl", HF_HUB_OFFLINE="1", PYTHONWARNINGS="ignore", **(env or {}))
    cmd = [str(VENV_BIN / args[0]), *args[1:]]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env, cwd=cwd)


def terminate_when(args: list[str], log: Path, pattern: str, timeout: int = 300) -> subprocess.CompletedProcess:
    """Run a console script in a subprocess, send it SIGTERM (``kill``) once its output matches the regex
    ``pattern``, and wait for it to exit; its exit status and output (``stdout``, stderr merged into it)."""
    import re
    import signal
    import time

    env = dict(os.environ, MUJOCO_GL="egl", HF_HUB_OFFLINE="1")
    with open(log, "w") as f:
        proc = subprocess.Popen([str(VENV_BIN / args[0]), *args[1:]], stdout=f, stderr=subprocess.STDOUT, env=env)
        deadline = time.time() + timeout
        while not re.search(pattern, log.read_text()) and time.time() < deadline and proc.poll() is None:
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        returncode = proc.wait(timeout=120)
    return subprocess.CompletedProcess(args, returncode, stdout=log.read_text())
