"""Where push-puck fails: for each lerobot-eval seed (900000000...), the checkpoint acts on tabletop-push-puck
at corner, planner off, 400 steps; the script prints how near the hand came to the puck, how far the puck
moved and in which direction against the one to the region, where it ended against the region (radius
0.05), and where the hand ended: near the region (where push-puck's goal image showed the hand) or near its
start. With a third argument `planner` the checkpoint plans subgoals as lerobot-eval's planner-on cells do.
Usage (repository root):
    PYTHONUNBUFFERED=1 .venv/bin/python results/push_puck_miss/miss.py CKPT EPISODES [planner]"""

import sys

import numpy as np
import torch
from lerobot.envs.utils import preprocess_observation
from lerobot.policies.factory import make_pre_post_processors

from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv
from lerobot_flap.inspection.episodes import load_flap

ckpt, episodes, task = sys.argv[1], int(sys.argv[2]), "tabletop-push-puck"
policy, pre = load_flap(ckpt)
policy.config.use_planner = sys.argv[3:] == ["planner"]
_, post = make_pre_post_processors(policy.config, pretrained_path=ckpt)
env = GoalMetaWorldEnv(task, "corner", episode_length=400)
rows = []
for seed in range(900000000, 900000000 + episodes):
    obs, _ = env.reset(seed=seed)
    e = env._env
    puck0, region = e.puck_pos[:2].copy(), e.region_pos[:2].copy()
    nearest, terminated, path = np.inf, False, []
    policy.reset()
    for _ in range(400):
        pixels = {k: v[None] for k, v in obs["pixels"].items()}
        batch = preprocess_observation({"pixels": pixels, "agent_pos": obs["agent_pos"][None]})
        batch["task"] = [task]
        with torch.no_grad():
            action = post(policy.select_action(pre(batch)))[0].numpy()
        obs, _, terminated, truncated, _ = env.step(action)
        nearest = min(nearest, float(np.linalg.norm(e.tcp_center[:2] - e.puck_pos[:2])))
        path.append(e.tcp_center.copy())
        path.append(e.tcp_center.copy())
        if terminated or truncated:
            break
    moved = e.puck_pos[:2] - puck0
    want = region - puck0
    cos = float(moved @ want / (np.linalg.norm(moved) * np.linalg.norm(want) + 1e-9))
    row = dict(
        seed=seed,
        success=bool(terminated),
        hand_puck_min=nearest,
        start_dist=float(np.linalg.norm(want)),
        moved=float(np.linalg.norm(moved)),
        direction_cos=cos,
        end_dist=float(np.linalg.norm(e.puck_pos[:2] - region)),
        puck=puck0.round(3).tolist(),
        region=region.round(3).tolist(),
        hand_at_100=path[min(99, len(path) - 1)].round(3).tolist(),
        hand_end=path[-1].round(3).tolist(),
        hand_end_to_region=float(np.linalg.norm(path[-1][:2] - region)),
        hand_end_to_start=float(np.linalg.norm(path[-1][:2] - path[0][:2])),
    )
    rows.append(row)
    print(
        " ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()), flush=True
    )
wins = sum(r["success"] for r in rows)
fails = [r for r in rows if not r["success"]]
print(f"{task}: {wins}/{episodes}")
if fails:
    untouched = sum(r["moved"] < 0.01 for r in fails)
    print(
        f"failures: {len(fails)}; puck never moved (< 1 cm) in {untouched}; of the moved, median direction "
        f"cos {np.median([r['direction_cos'] for r in fails if r['moved'] >= 0.01] or [np.nan]):.2f}, "
        f"median end distance {np.median([r['end_dist'] for r in fails]):.3f} (start "
        f"{np.median([r['start_dist'] for r in fails]):.3f})"
    )
print(
    f"the hand ended {np.median([r['hand_end_to_region'] for r in rows]):.3f} from the region and "
    f"{np.median([r['hand_end_to_start'] for r in rows]):.3f} from its start (xy medians)"
)
