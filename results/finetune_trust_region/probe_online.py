"""Which fine-tuning update keeps a held-out success: screened on one fixed set of exploring episodes.

usage (repository root): python results/finetune_trust_region/probe_online.py {rows,trust} OUT.json <flags>
(<flags>: lerobot-flap-finetune's)
The pre-trained pi explores 10 episodes (recorded, as fine-tuning's first two batches would be); then each arm
starts from the checkpoint's weights and a fresh Adam, takes K updates of Q, V and pi on batches of the arm's
mixture, and is evaluated as fine-tuning's in-run evaluation (eval_episodes seeded episodes, the planner on).
rows: the config's mixture ("mix"), online frames only ("online_only"), and Q and V on the config's mixture
with pi's AWR on the batch's online rows only ("actor_online"); trust: the config's mixture with
--trust_region at 100, 10 and 1."""

import copy
import json
import sys
import time

import torch
from lerobot.configs import parser

from lerobot_flap import losses
from lerobot_flap.online.config import FinetuneConfig
from lerobot_flap.online.loop import make_tuner

ARMS, OUT = sys.argv.pop(1), sys.argv.pop(1)
ACTOR_ROWS = {"mask": None, "online_only": False}  # pi's AWR rows: all, or the batch's online ones
_awr = losses.awr_actor_loss


def awr_on_rows(log_prob, advantage, *, beta, max_weight, mask=None):
    rows = ACTOR_ROWS["mask"]
    return _awr(
        log_prob, advantage, beta=beta, max_weight=max_weight, mask=mask if rows is None else rows.float()
    )


losses.awr_actor_loss = awr_on_rows


@parser.wrap()
def main(cfg: FinetuneConfig):
    cfg.validate()
    tuner, pre, post = make_tuner(cfg)
    policy = tuner.policy
    init = {k: v.clone() for k, v in policy.state_dict().items()}
    envs = cfg.env.create_envs(n_envs=cfg.n_envs, use_async_envs=False)
    vec = next(iter(next(iter(envs.values())).values()))
    seeds = [cfg.seed + 10**6 + i for i in range(cfg.eval_episodes)]

    def evaluate():
        wins = []
        for start in range(0, len(seeds), cfg.n_envs):
            batch = [seeds[(start + j) % len(seeds)] for j in range(cfg.n_envs)]
            episodes, _ = tuner.run_episodes(vec, pre, post, batch, explore=False, record=False)
            wins += [e["success"] for e in episodes[: len(seeds) - start]]
        return sum(wins) / len(wins)

    for b in range(2):
        tuner.run_episodes(
            vec,
            pre,
            post,
            [cfg.seed + b * cfg.n_envs + e for e in range(cfg.n_envs)],
            explore=True,
            record=True,
        )
    solved = sum(e["success"] for e in tuner.online_episodes)
    print(f"exploring: {solved} of {len(tuner.online_episodes)} solved", flush=True)
    latent_batch = tuner.latent_batch

    def stash():
        batch = latent_batch()
        ACTOR_ROWS["mask"] = batch.online if ACTOR_ROWS["online_only"] else None
        return batch

    tuner.latent_batch = stash
    base_fraction = tuner.mixing.offline_fraction
    arms = {  # name, offline fraction, pi on online rows only, updates, trust region
        "rows": [
            ("mix", base_fraction, False, 500, 0.0),
            ("online_only", 0.0, False, 500, 0.0),
            ("actor_online", base_fraction, True, 500, 0.0),
            ("actor_online", base_fraction, True, 2000, 0.0),
            ("online_only", 0.0, False, 2000, 0.0),
        ],
        "trust": [
            (f"trust_region_{w:g}", base_fraction, False, k, w)
            for w in (100.0, 10.0, 1.0)
            for k in (500, 2000)
        ],
    }[ARMS]
    rows = []
    for name, fraction, actor_online, k, weight in arms:
        ACTOR_ROWS["online_only"] = actor_online
        policy.load_state_dict(init)
        tuner.anchor = copy.deepcopy(policy.actor).requires_grad_(False) if weight else None
        tuner.trust_region = weight
        tuner.generator.manual_seed(cfg.seed)
        tuner.mixing.offline_fraction = fraction
        tuner.optimizer = torch.optim.Adam(tuner.optimizer.param_groups[0]["params"], lr=cfg.lr, foreach=True)
        t0 = time.perf_counter()
        for _ in range(k):
            tuner.gradient_step()
        rows.append(
            {
                "arm": name,
                "offline_fraction": fraction,
                "updates": k,
                "trust_region": weight,
                "exploring_solved": solved,
                "success_rate": evaluate(),
                "s": round(time.perf_counter() - t0, 1),
            }
        )
        print(json.dumps(rows[-1]), flush=True)
        with open(OUT, "w") as f:
            json.dump(rows, f, indent=1)
    vec.close()


if __name__ == "__main__":
    main()
