"""Does pi read the puck or the goal image's hand? Offline, on the training data: for each behaviour's
episodes, the first FRAMES frames with the episode's last frame as the goal, the cosine (xy) of pi's mean
action with the dataset's action and with the way from the hand to where the goal frame has it. On
push-puck the dataset's first moves go to the puck, not toward the goal's hand (the two cosines part); a pi
that reads the goal's hand follows the second. FRAMES is a range of frames (`0:15`, the default); GOAL
`last` (the default) or `settled`, the frame 20 steps after the episode's first success (where lerobot-eval's
goal images are rendered; the last frame if none). Usage (repository root):
    .venv/bin/python results/push_puck_miss/actor_probe.py CKPT DATASET_ROOT [FRAMES] [GOAL]"""

import json
import sys
from pathlib import Path

import numpy as np
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_flap.inspection.episodes import encode_episode, load_flap


def cos(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a * b).sum(-1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1) + 1e-9)


ckpt, root = sys.argv[1], Path(sys.argv[2])
first, frames = (int(x) for x in (sys.argv[3] if len(sys.argv) > 3 else "0:15").split(":"))
settled = sys.argv[4:] == ["settled"]
policy, pre = load_flap(ckpt)
dataset = LeRobotDataset("local/probe", root=root)
meta = [json.loads(line) for line in open(root / "meta" / "flap_episodes.jsonl")]
by_task: dict[str, list[tuple[int, int | None]]] = {}
for m in meta:
    by_task.setdefault(m["task"], []).append((m["episode_index"], m.get("success_step")))
eps = dataset.meta.episodes
print("behaviour | episodes | cos(data, goal hand) | cos(pi, data) | cos(pi, goal hand)")
for task, episodes in sorted(by_task.items()):
    c_dg, c_pd, c_pg = [], [], []
    for e, success_step in episodes[:40]:
        _, z, _ = encode_episode(policy, dataset, e)
        start, end = int(eps["dataset_from_index"][e]), int(eps["dataset_to_index"][e])
        rows = dataset.hf_dataset[start:end]  # the state and action columns, no image decoded twice
        state = torch.stack(rows["observation.state"]).float()
        # the preprocessor's own normalization: the state standardized, the action to [-1, 1] (pi's space)
        normed = pre({"observation.state": state, "action": torch.stack(rows["action"]).float()})
        g = min(success_step + 20, len(z) - 1) if settled and success_step is not None else len(z) - 1
        window = slice(first, min(frames, g))
        n = window.stop - window.start
        if n <= 0:
            continue
        with torch.no_grad():
            state_in = normed["observation.state"][window] if policy.config.use_state else None
            pi = policy.actor(z[window], z[g : g + 1].expand(n, -1), state_in).mean.numpy()
        data = normed["action"][window].numpy()
        to_goal_hand = (state[g, :2] - state[window, :2]).numpy()
        c_dg += list(cos(data[:, :2], to_goal_hand))
        c_pd += list(cos(pi[:, :2], data[:, :2]))
        c_pg += list(cos(pi[:, :2], to_goal_hand))
    print(
        f"{task} | {min(len(episodes), 40)} | {np.median(c_dg):+.2f} | {np.median(c_pd):+.2f} | "
        f"{np.median(c_pg):+.2f}"
    )
