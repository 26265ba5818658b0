"""Where each tabletop behaviour's collected episodes start and end the hand, against the evaluation's start
(0, 0.6, 0.2). Usage: .venv/bin/python results/reproduce_tasks_home/ends.py DATASET_ROOT"""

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
print("behaviour | episodes | starting at home | last frame's hand: mean (x, y, z) | std | within 5 cm of home")
for task in sorted(set(tasks.values())):
    rows = frames[frames.episode_index.isin([e for e, t in tasks.items() if t == task])]
    first = np.stack(rows[rows.frame_index == 0]["observation.state"].to_numpy())[:, :3]
    last = np.stack(rows.groupby("episode_index").tail(1)["observation.state"].to_numpy())[:, :3]
    at_home = np.mean(np.linalg.norm(first - home, axis=1) < 0.01)
    near = np.mean(np.linalg.norm(last - home, axis=1) < 0.05)
    print(f"{task} | {len(first)} | {at_home:.2f} | {last.mean(0).round(3)} | {last.std(0).round(3)} | {near:.2f}")
