"""A tiny FLAP checkpoint for the benchmarks that need one: a short collection and pre-training (a minute
here), built with the real console scripts."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

BIN = Path(sys.executable).parent
REPO_ID = "local/bench"


def tiny_checkpoint(folder: Path, *extra_collect_flags: str) -> tuple[Path, Path]:
    """Collect drawer-open-v3 and reach-v3 at ``corner3`` (3 episodes a pair, 60 steps) under ``folder`` and
    pre-train FLAP briefly on it; returns the dataset root and the ``pretrained_model`` folder."""
    root, run = folder / "data", folder / "train"
    quiet = {"check": True, "capture_output": True, "env": os.environ | {"HF_HUB_OFFLINE": "1"}}
    subprocess.run(
        [
            BIN / "lerobot-flap-collect",
            f"--root={root}",
            f"--repo_id={REPO_ID}",
            "--tasks=[drawer-open-v3,reach-v3]",
            "--cameras=[corner3]",
            "--episodes_per_pair=3",
            "--episode_length=60",
            *extra_collect_flags,
        ],
        **quiet,
    )
    subprocess.run(
        [
            BIN / "lerobot-train",
            "--policy.type=flap",
            f"--dataset.repo_id={REPO_ID}",
            f"--dataset.root={root}",
            f"--output_dir={run}",
            "--steps=60",
            "--batch_size=32",
            "--policy.backbone.steps=20",
            "--policy.backbone.hidden_channels=32",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--num_workers=0",
            "--save_freq=1000",
            "--policy.affordance.dt=20",
        ],
        **quiet,
    )
    return root, run / "checkpoints" / "last" / "pretrained_model"
