"""Which of a checkpoint's own functions tells a solved held-out episode from a failed one?

Runs exploring episodes the way `lerobot-flap-finetune` does (same flags), records mu_z and the goal's mu_z
at every step, and scores each episode by: the fine-tuning reward's cosine to the goal image, the cosine to
the commanded (sub)goal, the value V(mu_s, mu_g) and L2. Prints the AUC (solved vs failed) of each score's
maximum over the episode and saves the per-step traces (table.py reads them). Usage:
    OUT=traces.json EPISODES=50 python probe.py <lerobot-flap-finetune flags...>
"""

import json
import os

import numpy as np
import torch
from lerobot.configs import parser
from lerobot.utils.random_utils import set_seed
from sklearn.metrics import roc_auc_score

from lerobot_flap.online.config import FinetuneConfig
from lerobot_flap.online.loop import make_tuner
from lerobot_flap.rewards import cosine


@parser.wrap()
def main(cfg: FinetuneConfig):
    out_path, n_episodes = os.environ["OUT"], int(os.environ.get("EPISODES", "50"))
    cfg.validate()
    set_seed(cfg.seed)
    tuner, pre, post = make_tuner(cfg)  # as lerobot-flap-finetune builds it
    policy = tuner.policy
    trace = []
    act = policy.act

    def recording_act(batch, **kw):
        out = act(batch, **kw)
        trace.append((out[3].clone(), out[4].clone(), out[2].clone()))
        return out

    policy.act = recording_act
    envs = cfg.env.create_envs(n_envs=cfg.n_envs, use_async_envs=False)
    vec = next(iter(next(iter(envs.values())).values()))
    records = []
    with torch.no_grad():
        for start in range(0, n_episodes, cfg.n_envs):
            trace.clear()
            seeds = [cfg.seed + start + e for e in range(cfg.n_envs)]
            episodes, _ = tuner.run_episodes(vec, pre, post, seeds, explore=True, record=False)
            z = torch.stack([t[0] for t in trace], 1)  # (n, T, Z)
            g = torch.stack([t[1] for t in trace], 1)
            sub = torch.stack([t[2] for t in trace], 1)  # the commanded (sub)goal
            v = policy.value(z, g)
            cos = cosine(z, g)
            l2 = (z - g).norm(dim=-1)
            for e, ep in enumerate(episodes):
                T = ep["steps"] + 1
                records.append(
                    {
                        "seed": seeds[e],
                        "success": ep["success"],
                        "steps": ep["steps"],
                        "cos": cos[e, 1:T].tolist(),
                        "value": v[e, 1:T].tolist(),
                        "neg_l2": (-l2[e, 1:T]).tolist(),
                        "cos_subgoal": cosine(z[e, 1:T], sub[e, : T - 1]).tolist(),
                    }
                )
            print(f"{len(records)} episodes, {sum(r['success'] for r in records)} solved", flush=True)
    vec.close()
    y = np.array([r["success"] for r in records])
    for key in ("cos", "value", "neg_l2", "cos_subgoal"):
        best = np.array([max(r[key]) for r in records])
        auc = roc_auc_score(y, best) if 0 < y.sum() < len(y) else float("nan")
        solved = np.median(best[y]) if y.any() else float("nan")
        failed = np.median(best[~y])
        print(f"{key}: AUC of the episode max {auc:.3f}; solved median {solved:.3f}, failed {failed:.3f}")
    json.dump(records, open(out_path, "w"))


if __name__ == "__main__":
    main()
