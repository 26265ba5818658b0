"""The planner's subgoals on a composite tabletop task's first EPISODES lerobot-eval starts (seeds 900000000...),
offline: how far they lie from the data (the nearest of PER_BEHAVIOUR episodes' frames per behaviour, every
other frame, in mu_z), how near any gets to the oracle's intermediate (the first stage's own goal image, as
results/tabletop_blue/oracle.py uses it) relative to the start, and how much of the start-goal distance the last
planned subgoal covers; for several planner settings. Also one affordance step from dataset frames. Usage:
    .venv/bin/python results/affordance_loss/plans.py CKPT REPO_ID DATA_ROOT flap-task-a EPISODES PER_BEHAVIOUR"""
import sys, json
import numpy as np, torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv
from lerobot_flap.envs.tabletop import TASK_STAGES
from lerobot_flap.inspection.episodes import load_flap, encode_episode

ckpt, repo_id, root, task = sys.argv[1:5]
n_eps, per_beh = int(sys.argv[5]), int(sys.argv[6])
policy, pre = load_flap(ckpt)
ds = LeRobotDataset(repo_id, root=root)
meta = [json.loads(l) for l in open(f"{root}/meta/flap_episodes.jsonl")]
chosen, count = [], {}
for m in meta:
    if count.get(m["task"], 0) < per_beh:
        chosen.append(m); count[m["task"]] = count.get(m["task"], 0) + 1
refs, pairs = [], []
for m in chosen:
    _, z, _ = encode_episode(policy, ds, m["episode_index"])
    refs.append(z[::2]); pairs.append((z[:-20], z[20:]))
refs = torch.cat(refs)
za = torch.cat([p[0] for p in pairs]); zb = torch.cat([p[1] for p in pairs])
# one affordance step from real frames: prior sample vs the real frame 20 later
g = torch.Generator().manual_seed(0)
with torch.no_grad():
    idx = torch.randperm(len(za), generator=g)[:500]
    u = torch.randn(len(idx), 1, 1, policy.affordance.u_dim, generator=g)
    pred = policy.affordance.rollout(za[idx], u)[:, 0, 0]
    u0 = policy.affordance.rollout(za[idx], torch.zeros_like(u))[:, 0, 0]
def nn_d(x): return torch.cdist(x, refs).min(1).values
print(f"refs {len(refs)}; real frame->+20: |dz| {float((zb[idx]-za[idx]).norm(dim=1).mean()):.2f}")
print(f"one step prior: nn-dist {float(nn_d(pred).mean()):.2f}, err to real+20 {float((pred-zb[idx]).norm(dim=1).mean()):.2f}, step {float((pred-za[idx]).norm(dim=1).mean()):.2f}")
print(f"one step u=0:   nn-dist {float(nn_d(u0).mean()):.2f}, err to real+20 {float((u0-zb[idx]).norm(dim=1).mean()):.2f}")
print(f"real held frames (every other frame, odd) nn-dist: {float(nn_d(torch.cat([p[0][1::2] for p in pairs])[:500]).mean()):.2f}")

def enc(img):
    x = torch.from_numpy(np.ascontiguousarray(img)).permute(2, 0, 1)[None].float() / 255
    with torch.no_grad():
        return policy.encoder(policy.backbone.features(x))[0]
first = TASK_STAGES[task][0]
env, sub = GoalMetaWorldEnv(task, "corner", episode_length=400), GoalMetaWorldEnv(f"tabletop-{first}", "corner")
starts = []
for seed in range(900000000, 900000000 + n_eps):
    obs, _ = env.reset(seed=seed); sobs, _ = sub.reset(seed=env.episode_seed)
    starts.append((enc(obs["pixels"]["image"]), enc(obs["pixels"]["goal"]), enc(sobs["pixels"]["goal"])))
cfg = policy.config.planner
variants = {"default K8": dict(num_subgoals=8), "eta3=1 K8": dict(num_subgoals=8, eta=[1, 1, 1.0]),
            "eta3=10 K8": dict(num_subgoals=8, eta=[1, 1, 10.0]), "no V K8": dict(num_subgoals=8, eta=[0, 0, 0.1]),
            "vmax-2 K8": dict(num_subgoals=8, v_min=-20.0, v_max=-12.0), "default K4": dict(num_subgoals=4)}
base = {k: getattr(cfg, k) for k in ("num_subgoals", "eta", "v_min", "v_max")}
for name, ov in variants.items():
    for k, v in {**base, **ov}.items(): setattr(cfg, k, v)
    nd, ratio, fin = [], [], []
    for z0, zg, zi in starts:
        policy.reset()
        with torch.no_grad(): sg = policy.plan(z0, zg)[0][:-1]
        nd.append(float(nn_d(sg).mean())); ratio.append(float((sg - zi).norm(dim=1).min() / (z0 - zi).norm()))
        fin.append(float((sg[-1] - zg[0]).norm() / (z0 - zg).norm()))
    print(f"{name:12s} subgoal nn-dist {np.mean(nd):.2f}  min|sg-i|/|s-i| {np.mean(ratio):.2f}  |last-g|/|s-g| {np.mean(fin):.2f}", flush=True)
