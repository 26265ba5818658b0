"""Where push-v3 loses the puck: linear probes of the puck's xy position from what a FLAP checkpoint sees.

Frames come from fresh push-v3 episodes at `corner` (seeds 800000000 + i, never collected), each taken after
a random 0-40 steps of the GradualPush expert so the hand is anywhere on its way in. Ridge regressions
(scikit-learn, 5-fold cross-validated alpha) from the raw pixels, the VQ-VAE features the lossy encoder
reads and its means mu_z (what the actor reads) to the puck's xy; the error on held-out frames in cm.
Usage (from the repository root):
    .venv/bin/python results/push_probe/probe.py CKPT [FRAMES] > results/push_probe/probe_<name>.txt
"""

import sys

import numpy as np
import torch
from sklearn.linear_model import RidgeCV
from sklearn.model_selection import train_test_split
from tqdm import tqdm

from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv
from lerobot_flap.inspection.episodes import load_flap

ckpt = sys.argv[1]
n = int(sys.argv[2]) if len(sys.argv) > 2 else 400
policy, _ = load_flap(ckpt)
size = policy.config.image_size
env = GoalMetaWorldEnv("push-v3", "corner", image_size=size, episode_length=150)
rng = np.random.default_rng(0)
images, pucks = [], []
for i in tqdm(range(n), desc="frames"):
    obs, _ = env.reset(seed=800_000_000 + i)
    for _ in range(rng.integers(0, 41)):
        obs, *_ = env.step(env.expert_action())
    images.append(obs["pixels"]["image"])
    pucks.append(env._raw_obs[4:6].copy())
images = torch.from_numpy(np.stack(images)).permute(0, 3, 1, 2).float() / 255.0
pucks = np.stack(pucks)
with torch.no_grad():
    feats = policy.backbone.features(images)
    mu = policy.encoder(feats)[0]
inputs = {"pixels": images.flatten(1).numpy(), "VQ-VAE features": feats.flatten(1).numpy(), "mu_z": mu.numpy()}
print(f"checkpoint {ckpt}, {n} frames at {size} px, puck xy spread (std) {100 * pucks.std(0).round(4)} cm")
print(f"{'input':<16} {'dims':>6} {'held-out abs. error x, y (cm)':>30}  R^2")
for name, x in inputs.items():
    xtr, xte, ytr, yte = train_test_split(x, pucks, test_size=0.25, random_state=0)
    model = RidgeCV(alphas=np.logspace(-3, 4, 15)).fit(xtr, ytr)
    err = np.abs(model.predict(xte) - yte).mean(0) * 100
    print(f"{name:<16} {x.shape[1]:>6} {err[0]:>24.2f} {err[1]:>5.2f}  {model.score(xte, yte):.3f}")
