"""The planner's subgoals on a composite task's first EPISODES lerobot-eval starts, each with its nearest
dataset frame (behaviour @ frame, and the episode's success step), for K subgoals (a comma list). Usage:
    .venv/bin/python results/affordance_loss/nearest.py CKPT REPO_ID DATA_ROOT flap-task-a EPISODES PER_BEHAVIOUR 4,8"""
import sys, json
import numpy as np, torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv
from lerobot_flap.envs.tabletop import TASK_STAGES
from lerobot_flap.inspection.episodes import load_flap, encode_episode

ckpt, repo_id, root, task = sys.argv[1:5]
n_eps, per_beh = int(sys.argv[5]), int(sys.argv[6])
K = [int(k) for k in sys.argv[7].split(",")]
policy, pre = load_flap(ckpt)
ds = LeRobotDataset(repo_id, root=root)
meta = [json.loads(l) for l in open(f"{root}/meta/flap_episodes.jsonl")]
chosen, count = [], {}
for m in meta:
    b = m["task"]
    if count.get(b, 0) < per_beh:
        chosen.append(m); count[b] = count.get(b, 0) + 1
refs, labels = [], []
for m in chosen:
    _, z, _ = encode_episode(policy, ds, m["episode_index"])
    for t in range(0, len(z), 2):
        refs.append(z[t]); labels.append((m["task"].removeprefix("tabletop-"), t, m["success_step"]))
refs = torch.stack(refs)
print("reference frames", len(refs), flush=True)

def enc(img):
    x = torch.from_numpy(np.ascontiguousarray(img)).permute(2, 0, 1)[None].float() / 255
    with torch.no_grad():
        return policy.encoder(policy.backbone.features(x))[0]

def near(z):
    d = torch.cdist(z[None], refs)[0]
    i = int(d.argmin()); b, t, s = labels[i]
    return f"{b}@{t}(succ {s}) d={float(d[i]):.2f}"

first = TASK_STAGES[task][0]
env, sub = GoalMetaWorldEnv(task, "corner", episode_length=400), GoalMetaWorldEnv(f"tabletop-{first}", "corner")
for seed in range(900000000, 900000000 + n_eps):
    obs, _ = env.reset(seed=seed)
    sobs, _ = sub.reset(seed=env.episode_seed)
    z0, zg, zi = enc(obs["pixels"]["image"]), enc(obs["pixels"]["goal"]), enc(sobs["pixels"]["goal"])
    print(f"\nseed {seed}: start {near(z0[0])} | inter(oracle) {near(zi[0])} | goal {near(zg[0])}")
    print(f"  |s-i| {float((z0-zi).norm()):.2f} |i-g| {float((zi-zg).norm()):.2f} |s-g| {float((z0-zg).norm()):.2f}"
          f"  V(s,g) {float(policy.value(z0, zg)):.1f} V(s,i) {float(policy.value(z0, zi)):.1f} V(i,g) {float(policy.value(zi, zg)):.1f}")
    for k in K:
        policy.config.planner.num_subgoals = k
        policy.planner.cfg.num_subgoals = k
        policy.reset()
        with torch.no_grad():
            sg = policy.plan(z0, zg)[0]
            chain = torch.cat([z0, sg])
            v = [float(policy.value(chain[j:j+1], chain[j+1:j+2])) for j in range(k)]
        print(f"  K={k}:")
        for j in range(k):
            print(f"    sg{j}: {near(sg[j])} |sg-i| {float((sg[j]-zi[0]).norm()):.2f} |sg-g| {float((sg[j]-zg[0]).norm()):.2f} V(prev,sg) {v[j]:.1f}")
