"""Where push-puck fails: for N lerobot-eval seeds (900000000...), the checkpoint acts on tabletop-push-puck
at corner, 400 steps; the script prints how near the hand came to the puck, how far the puck moved and in
which direction against the one to the region, where it ended against the region (radius 0.05), and where
the hand ended: near the region (where push-puck's goal image showed the hand) or near its start. A third
argument `planner` plans subgoals as lerobot-eval's planner-on cells do (`off`: it does not). With a fourth,
a dataset root, the episodes are that collection's own push-puck episodes (their seeds and its layout, the
hand start drawn from its box) instead of lerobot-eval's. Usage (repository root):
    PYTHONUNBUFFERED=1 .venv/bin/python results/push_puck_miss/miss.py CKPT N [planner|off] [DATASET]"""

import json
import sys
from pathlib import Path

import numpy as np
import torch
from lerobot.envs.utils import preprocess_observation
from lerobot.policies.factory import make_pre_post_processors

from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv
from lerobot_flap.envs.tabletop import TabletopLayout
from lerobot_flap.inspection.episodes import load_flap

ckpt, episodes, task = sys.argv[1], int(sys.argv[2]), "tabletop-push-puck"
policy, pre = load_flap(ckpt)
policy.config.use_planner = sys.argv[3:] == ["planner"]
_, post = make_pre_post_processors(policy.config, pretrained_path=ckpt)


def cos(a: np.ndarray, b: np.ndarray) -> float:
    return float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b) + 1e-9))


seeds, layout = range(900000000, 900000000 + episodes), None
if len(sys.argv) > 4:  # the training data's own initial states
    meta = Path(sys.argv[4]) / "meta"
    plan = json.loads((meta / "flap_collection_plan.json").read_text())
    layout = TabletopLayout(**{k: tuple(v) if isinstance(v, list) else v for k, v in plan["layout"].items()})
    lines = (json.loads(line) for line in (meta / "flap_episodes.jsonl").read_text().splitlines())
    seeds = [m["seed"] for m in lines if m["task"] == task][:episodes]
env = GoalMetaWorldEnv(task, "corner", image_size=policy.config.image_size, episode_length=400, layout=layout)
rows = []
for seed in seeds:
    obs, _ = env.reset(seed=seed)
    e = env._env
    puck0, region = e.puck_pos[:2].copy(), e.region_pos[:2].copy()
    nearest, terminated, path, agree = np.inf, False, [], []
    policy.reset()
    for _ in range(400):
        pixels = {k: v[None] for k, v in obs["pixels"].items()}
        batch = preprocess_observation({"pixels": pixels, "agent_pos": obs["agent_pos"][None]})
        batch["task"] = [task]
        with torch.no_grad():
            action = post(policy.select_action(pre(batch)))[0].numpy()
        if len(path) < 60:  # the moves against the expert's from the same state, while it goes for the puck
            agree.append(float(cos(action[:2], env.expert_action()[:2])))
        obs, _, terminated, truncated, _ = env.step(action)
        nearest = min(nearest, float(np.linalg.norm(e.tcp_center[:2] - e.puck_pos[:2])))
        path.append(e.tcp_center.copy())
        if terminated or truncated:
            break
    moved = e.puck_pos[:2] - puck0
    want = region - puck0
    row = dict(
        seed=seed,
        success=bool(terminated),
        hand_puck_min=nearest,
        start_dist=float(np.linalg.norm(want)),
        moved=float(np.linalg.norm(moved)),
        direction_cos=cos(moved, want),
        end_dist=float(np.linalg.norm(e.puck_pos[:2] - region)),
        puck=puck0.round(3).tolist(),
        region=region.round(3).tolist(),
        moves_cos=[round(float(np.median(agree[i : i + 15])), 2) for i in range(0, len(agree), 15)],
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
    f"moves against the expert's, steps 0-14, 15-29, 30-44, 45-59: cos "
    f"{np.median([r['moves_cos'] for r in rows if len(r['moves_cos']) == 4], axis=0).round(2).tolist()}; "
    f"the hand ended {np.median([r['hand_end_to_region'] for r in rows]):.3f} from the region and "
    f"{np.median([r['hand_end_to_start'] for r in rows]):.3f} from its start (xy medians)"
)
