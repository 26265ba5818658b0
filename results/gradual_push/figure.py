"""The push expert's approach, MetaWorld's vs GradualPush: the hand's height above the puck against its xy
distance to it, five seeded push-v3 episodes each (no action noise), until the push begins. Writes
approach.png beside this file. Usage (from the repository root): .venv/bin/python results/gradual_push/figure.py
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from metaworld.policies import SawyerPushV3Policy

from lerobot_flap.envs.metaworld_suite import GradualPush, make_metaworld_env

env, _ = make_metaworld_env("push-v3", "corner", 48)
fig, axes = plt.subplots(1, 2, figsize=(9, 3.4), sharey=True)
for ax, (name, expert) in zip(
    axes, [("MetaWorld's SawyerPushV3Policy", SawyerPushV3Policy()), ("GradualPush", GradualPush())]
):
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        xy, dz = [], []
        for _ in range(150):
            d, h = np.linalg.norm(obs[:2] - obs[4:6]), obs[2] - obs[6]
            if d < 0.02 and h < 0.04:  # at the puck: the push begins
                break
            xy.append(100 * d), dz.append(100 * h)
            obs, *_ = env.step(expert.get_action(obs))
        ax.plot(xy, dz, ".-", ms=3, lw=1, label=f"seed {seed}")
    ax.axvline(2, color="grey", ls=":", lw=1)
    ax.set_title(name, fontsize=10)
    ax.set_xlabel("hand to puck, xy (cm)")
axes[0].set_ylabel("hand above puck (cm)")
axes[1].legend(fontsize=7)
fig.tight_layout()
fig.savefig(Path(__file__).with_name("approach.png"), dpi=120)
