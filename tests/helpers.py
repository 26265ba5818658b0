"""Test-only helpers: the tiny CLI flags and the console scripts in a subprocess; the in-process fixtures
(tiny configs and policies, the toy dataset, lerobot-train's inner loop) are in ``lerobot_flap.testing``."""

import os
import subprocess
import sys
from pathlib import Path

import lerobot_flap  # noqa: F401  (registers "flap")
from lerobot_flap.testing import (
    TOY_REPO,
    make_small_policy,
    make_toy_dataset,
    small_config,
    train,
    train_step,
)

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

__all__ = [
    "TOY_REPO",
    "make_toy_dataset",
    "small_config",
    "make_small_policy",
    "train",
    "train_step",
    "run_cli",
    "terminate_when",
    "SMALL_CLI",
    "VENV_BIN",
]


def run_cli(
    args: list[str], timeout: int = 600, cwd: str | None = None, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess:
    """Run one of the venv's console scripts (``lerobot-train``, ...) in a subprocess (offline; ``env`` adds
    environment variables)."""
    env = dict(os.environ, MUJOCO_GL="egl", HF_HUB_OFFLINE="1", PYTHONWARNINGS="ignore", **(env or {}))
    cmd = [str(VENV_BIN / args[0]), *args[1:]]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env, cwd=cwd)


def terminate_when(
    args: list[str], log: Path, pattern: str, timeout: int = 300, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess:
    """Run a console script in a subprocess, send it SIGTERM (``kill``) once its output matches the regex
    ``pattern``, and wait for it to exit; its exit status and output (``stdout``, stderr merged into it);
    ``env`` adds environment variables."""
    import re
    import signal
    import time

    env = dict(os.environ, MUJOCO_GL="egl", HF_HUB_OFFLINE="1", **(env or {}))
    with open(log, "w") as f:
        proc = subprocess.Popen(
            [str(VENV_BIN / args[0]), *args[1:]], stdout=f, stderr=subprocess.STDOUT, env=env
        )
        deadline = time.time() + timeout
        while not re.search(pattern, log.read_text()) and time.time() < deadline and proc.poll() is None:
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        returncode = proc.wait(timeout=120)
    return subprocess.CompletedProcess(args, returncode, stdout=log.read_text())
