"""Which of fine-tuning's updates take a held-out success, and which keep it: a few updates, then a score.

usage (repository root): python results/finetune_trust_region/probe.py {offline,rows,trust} OUT.json <flags>
(<flags>: lerobot-flap-finetune's; they build the run as it would, make_tuner). Each arm starts from the
checkpoint's weights, takes K updates of Q, V and pi, and is scored as fine-tuning's in-run evaluation
(eval_episodes seeded episodes, the planner on).

offline: no exploring episode runs, so every update is on offline frames only; a fresh Adam (fine-tuning's) at
two learning rates, and pre-training's own Adam moments for Q, V and pi.
rows, trust: the pre-trained pi first explores 10 episodes (recorded, as fine-tuning's first two batches
would be), then every arm trains on that fixed buffer with a fresh Adam. rows: the config's mixture ("mix"),
online frames only ("online_only"), and Q and V on the mixture with pi's AWR on the batch's online rows only
("actor_online"); trust: the mixture with --trust_region at 100, 10 and 1.
"""

import copy
import json
import sys
import time

import torch
from lerobot.configs import parser
from safetensors.torch import load_file

from lerobot_flap import losses
from lerobot_flap.online.config import FinetuneConfig
from lerobot_flap.online.loop import make_tuner

MODE, OUT = sys.argv.pop(1), sys.argv.pop(1)
ACTOR_ROWS = {"mask": None, "online_only": False}  # pi's AWR rows: all, or the batch's online ones
_awr = losses.awr_actor_loss


def awr_on_rows(log_prob, advantage, *, beta, max_weight, mask=None):
    rows = ACTOR_ROWS["mask"]
    return _awr(
        log_prob, advantage, beta=beta, max_weight=max_weight, mask=mask if rows is None else rows.float()
    )


losses.awr_actor_loss = awr_on_rows


def pretraining_adam(tuner, ckpt, lr):
    """An Adam over the tuner's Q, V and pi parameters holding pre-training's moments for them (its latent
    group: the parameters outside the backbone and the averaged copies, in named_parameters order)."""
    state = load_file(str(ckpt / "training_state" / "optimizer_state.safetensors"))
    groups = json.loads((ckpt / "training_state" / "optimizer_param_groups.json").read_text())
    averaged = ("backbone.", "critic_target.", "actor_ema.", "planning_value.")
    names = [n for n, _ in tuner.policy.named_parameters() if not n.startswith(averaged)]
    assert len(groups[1]["params"]) == len(names), (len(groups[1]["params"]), len(names))
    by_name = dict(zip(names, groups[1]["params"], strict=True))
    opt = torch.optim.Adam(tuner.optimizer.param_groups[0]["params"], lr=lr)
    for name, p in tuner.policy.named_parameters():
        if p.requires_grad:
            i = by_name[name]
            opt.state[p] = {k: state[f"state/{i}/{k}"].clone() for k in ("step", "exp_avg", "exp_avg_sq")}
    return opt


def arms(mode: str, fraction: float) -> list[dict]:
    """Each arm: its row's fields (``adam``, ``lr``, ``offline_fraction``, ``actor_online``, ``updates``,
    ``trust_region``)."""
    base = {"adam": "fresh", "lr": 3e-4, "offline_fraction": fraction, "actor_online": False}
    base["trust_region"] = 0.0
    if mode == "offline":
        return (
            [base | {"updates": k} for k in (0, 1, 10, 100)]
            + [base | {"adam": "pretraining", "updates": k} for k in (10, 100, 1000)]
            + [base | {"lr": 3e-5, "updates": 100}]
        )
    if mode == "rows":
        return [
            base | {"arm": "mix", "updates": 500},
            base | {"arm": "online_only", "offline_fraction": 0.0, "updates": 500},
            base | {"arm": "actor_online", "actor_online": True, "updates": 500},
            base | {"arm": "actor_online", "actor_online": True, "updates": 2000},
            base | {"arm": "online_only", "offline_fraction": 0.0, "updates": 2000},
        ]
    return [
        base | {"arm": f"trust_region_{w:g}", "trust_region": w, "updates": k}
        for w in (100.0, 10.0, 1.0)
        for k in (500, 2000)
    ]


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

    solved = None
    if MODE != "offline":
        for b in range(2):
            batch = [cfg.seed + b * cfg.n_envs + e for e in range(cfg.n_envs)]
            tuner.run_episodes(vec, pre, post, batch, explore=True, record=True)
        solved = sum(e["success"] for e in tuner.online_episodes)
        print(f"exploring: {solved} of {len(tuner.online_episodes)} solved", flush=True)
    latent_batch = tuner.latent_batch

    def stash():
        batch = latent_batch()
        ACTOR_ROWS["mask"] = batch.online if ACTOR_ROWS["online_only"] else None
        return batch

    tuner.latent_batch = stash
    rows = []
    for arm in arms(MODE, tuner.mixing.offline_fraction):
        policy.load_state_dict(init)
        tuner.generator.manual_seed(cfg.seed)
        tuner.mixing.offline_fraction = arm["offline_fraction"]
        ACTOR_ROWS["online_only"] = arm["actor_online"]
        tuner.trust_region = arm["trust_region"]
        tuner.anchor = copy.deepcopy(policy.actor).requires_grad_(False) if arm["trust_region"] else None
        params = tuner.optimizer.param_groups[0]["params"]
        tuner.optimizer = (
            pretraining_adam(tuner, cfg.policy.pretrained_path.parent, arm["lr"])
            if arm["adam"] == "pretraining"
            else torch.optim.Adam(params, lr=arm["lr"], foreach=True)
        )
        t0 = time.perf_counter()
        before = [p.detach().clone() for p in policy.actor.parameters()]
        for _ in range(arm["updates"]):
            tuner.gradient_step()
        after = [p.detach() for p in policy.actor.parameters()]
        moved = sum((a - b).pow(2).sum() for a, b in zip(after, before, strict=True))
        rows.append(
            arm
            | {
                "exploring_solved": solved,
                "actor_weight_change_l2": round(moved.sqrt().item(), 4),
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
