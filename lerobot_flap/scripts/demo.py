"""``make demo``: the embedded default end to end, on this machine, with nothing downloaded.

1. builds a small learnable image dataset (a LeRobotDataset written by the toy generator);
2. trains FLAP on it with LeRobot's own ``lerobot-train`` (backbone stage, cache, latent stage);
3. loads the checkpoint with LeRobot's factory and acts toward a goal image.

Outputs land in ``outputs/demo`` (printed at the end).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import time
from pathlib import Path

import torch

OUT = Path("outputs/demo")
REPO = "local/flap_demo_toy"


def _bin(name: str) -> str:
    return str(Path(sys.executable).parent / name)


def main() -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.policies.factory import get_policy_class, make_pre_post_processors

    from lerobot_flap.data.toy import make_toy_dataset

    if OUT.exists():
        shutil.rmtree(OUT)
    OUT.mkdir(parents=True)
    t0 = time.time()
    root = OUT / "data" / "toy"
    print(f"[1/3] building a toy dataset at {root}")
    make_toy_dataset(root, repo_id=REPO, episode_lengths=[60] * 30, n_cameras=1)

    run = OUT / "train"
    print(f"[2/3] lerobot-train --policy.type=flap ... -> {run}")
    cmd = [
        _bin("lerobot-train"), "--policy.type=flap", f"--dataset.repo_id={REPO}", f"--dataset.root={root}",
        f"--output_dir={run}", "--policy.push_to_hub=false", "--policy.device=cpu",
        "--steps=1200", "--batch_size=64", "--save_freq=600", "--log_freq=100", "--num_workers=0",
        "--policy.backbone.steps=300", "--policy.backbone.hidden_channels=32",
        "--policy.backbone.residual_channels=32", "--policy.backbone.num_residual_layers=1",
        "--policy.affordance.dt=10", "--policy.iql.discount=0.95",
    ]
    subprocess.run(cmd, check=True)

    ckpt = run / "checkpoints" / "last" / "pretrained_model"
    print(f"[3/3] loading {ckpt} and acting toward goal images")
    policy = get_policy_class("flap").from_pretrained(ckpt)
    pre, post = make_pre_post_processors(policy.config, pretrained_path=str(ckpt))
    dataset = LeRobotDataset(REPO, root=root)
    key = policy.config.image_key
    ep = dataset.meta.episodes
    errors = []
    for e in range(5):
        start, end = int(ep["dataset_from_index"][e]), int(ep["dataset_to_index"][e])
        first, goal = dataset[start], dataset[end - 1]
        obs = {key: first[key], "observation.images.goal": goal[key], "observation.state": first["observation.state"]}
        action = post(policy.select_action(pre(obs)))[0]
        wanted = goal["observation.state"][:2] - first["observation.state"][:2]
        cos = torch.nn.functional.cosine_similarity(action, wanted, dim=0).item()
        errors.append(cos)
        print(f"  episode {e}: action {action.numpy().round(2)}  toward goal {wanted.numpy().round(2)}  cos {cos:+.2f}")
    print(f"mean cosine(action, direction to goal) over 5 start/goal pairs: {sum(errors) / len(errors):+.2f}")
    print(f"demo finished in {time.time() - t0:.0f} s; outputs in {OUT.resolve()}")


if __name__ == "__main__":
    main()
