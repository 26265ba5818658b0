import os
import sys

import numpy as np
import torch
from lerobot.configs.policies import PreTrainedConfig
from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
from safetensors.torch import load_file

from lerobot_flap.modeling_flap import FLAPPolicy

ck, repo, root = sys.argv[1:4]
cfg = PreTrainedConfig.from_pretrained(ck); meta = LeRobotDatasetMetadata(repo, root=root)
pol = FLAPPolicy(cfg, dataset_meta=meta)
sd = load_file(os.path.join(ck, "model.safetensors")); pol.load_state_dict({k: v for k, v in sd.items() if k.startswith("backbone.")}, strict=False)
pol.num_updates.fill_(cfg.backbone.steps)
cache = pol.feature_cache()
tab = pol._frames.table
state = np.stack(tab.column("observation.state").to_numpy(zero_copy_only=False))[:, :3]
with torch.no_grad():
    F = pol.backbone.features_from_codes(cache.codes).numpy()
codes = cache.codes.numpy().reshape(len(F), -1)
ep = np.asarray(tab.column("episode_index").to_numpy())
tr, te = ep % 5 != 0, ep % 5 == 0
def ridge(X, y, lam):
    mu, sd = X[tr].mean(0), X[tr].std(0) + 1e-3
    Xs = (X - mu) / sd
    A = Xs[tr].T @ Xs[tr] + lam * np.eye(X.shape[1]); w = np.linalg.solve(A, Xs[tr].T @ (y[tr] - y[tr].mean(0)))
    pred = Xs[te] @ w + y[tr].mean(0)
    return 1 - ((pred - y[te]) ** 2).sum(0) / ((y[te] - y[te].mean(0)) ** 2).sum(0), np.sqrt(((pred - y[te]) ** 2).mean(0))
for lam in [1, 100]:
    print("features lam", lam, "R2, RMSE(m)", *[np.round(v, 3) for v in ridge(F, state, lam)])
# one-hot codes
oh = np.zeros((len(F), codes.shape[1] * 0 + 1))
print("state std (m)", np.round(state.std(0), 3), "distinct codes used", len(np.unique(codes)), "frac cells changing", (codes.std(0) > 0).mean())
