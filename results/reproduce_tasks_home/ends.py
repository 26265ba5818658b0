"""Where each tabletop behaviour's collected episodes start and end the hand, against the evaluation's start
(0, 0.6, 0.2), and how far the hand still travels over each episode's last 10 frames.
Usage: .venv/bin/python results/reproduce_tasks_home/ends.py DATASET_ROOT"""

import glob
import json
import sys

import numpy as np
import pandas as pd

root = sys.argv[1]
frames = pd.concat(
    pd.read_parquet(f, columns=["episode_index", "frame_index", "observation.state"])
    for f in sorted(glob.glob(f"{root}/data/*/*.parquet"))
)
tasks = {r["episode_index"]: r["task"] for r in map(json.loads, open(f"{root}/meta/flap_episodes.jsonl"))}
home = np.array([0.0, 0.6, 0.2])
print(
    "behaviour | episodes | starting at home | last frame's hand: mean (x, y, z) | std | "
    "within 5 cm of home | travel over the last 10 frames, median (cm)"
)
for task in sorted(set(tasks.values())):
    hands = [
        np.stack(rows["observation.state"].to_numpy())[:, :3]
        for _, rows in frames[frames.episode_index.isin([e for e, t in tasks.items() if t == task])].groupby(
            "episode_index"
        )
    ]
    first, last = np.stack([h[0] for h in hands]), np.stack([h[-1] for h in hands])
    at_home = np.mean(np.linalg.norm(first - home, axis=1) < 0.01)
    near = np.mean(np.linalg.norm(last - home, axis=1) < 0.05)
    travel = 100 * np.median([np.linalg.norm(h[-1] - h[-11]) for h in hands])
    mean, std = last.mean(0).round(3), last.std(0).round(3)
    print(f"{task} | {len(hands)} | {at_home:.2f} | {mean} | {std} | {near:.2f} | {travel:.1f}")
