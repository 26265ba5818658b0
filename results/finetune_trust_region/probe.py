"""Does a held-out success survive a few offline updates, with a fresh Adam and with pre-training's own?

usage (repository root): python results/finetune_trust_region/probe.py OUT.json <lerobot-flap-finetune flags>
The flags build the run as lerobot-flap-finetune would (make_tuner); no exploring episode runs, so every
update is on offline frames only. Each arm starts from the checkpoint's weights, takes K updates of Q, V and
pi, and is evaluated as fine-tuning's in-run evaluation (eval_episodes seeded episodes, planner on)."""

import json
import sys
import time

import torch
from lerobot.configs import parser
from safetensors.torch import load_file

from lerobot_flap.online.config import FinetuneConfig
from lerobot_flap.online.loop import make_tuner

OUT = sys.argv.pop(1)


def pretraining_adam(tuner, ckpt):
    """An Adam over the tuner's Q, V and pi parameters holding pre-training's moments for them (its latent
    group: the parameters outside the backbone and the averaged copies, in named_parameters order)."""
    state = load_file(str(ckpt / "training_state" / "optimizer_state.safetensors"))
    groups = json.loads((ckpt / "training_state" / "optimizer_param_groups.json").read_text())
    averaged = ("backbone.", "critic_target.", "actor_ema.", "planning_value.")
    names = [n for n, _ in tuner.policy.named_parameters() if not n.startswith(averaged)]
    ids = groups[1]["params"]
    assert len(ids) == len(names), (len(ids), len(names))
    by_name = dict(zip(names, ids, strict=True))
    params = dict(tuner.policy.named_parameters())
    opt = torch.optim.Adam(
        tuner.optimizer.param_groups[0]["params"], lr=tuner.optimizer.param_groups[0]["lr"]
    )
    for name, p in params.items():
        if p.requires_grad:
            i = by_name[name]
            opt.state[p] = {k: state[f"state/{i}/{k}"].clone() for k in ("step", "exp_avg", "exp_avg_sq")}
    return opt


@parser.wrap()
def main(cfg: FinetuneConfig):
    cfg.validate()
    tuner, pre, post = make_tuner(cfg)
    policy = tuner.policy
    ckpt = cfg.policy.pretrained_path.parent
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

    arms = [("fresh", 3e-4, k) for k in (0, 1, 10, 100)]
    arms += [("pretraining", 3e-4, k) for k in (10, 100, 1000)]
    arms += [("fresh", 3e-5, 100)]
    rows = []
    for adam, lr, k in arms:
        policy.load_state_dict(init)
        tuner.generator.manual_seed(cfg.seed)
        tuner.optimizer = torch.optim.Adam(tuner.optimizer.param_groups[0]["params"], lr=lr, foreach=True)
        if adam == "pretraining":
            tuner.optimizer = pretraining_adam(tuner, ckpt)
            for g in tuner.optimizer.param_groups:
                g["lr"] = lr
        t0 = time.perf_counter()
        with torch.no_grad():
            before = [p.clone() for p in policy.actor.parameters()]
        for _ in range(k):
            tuner.gradient_step()
        moved = (
            sum((p - b).pow(2).sum() for p, b in zip(policy.actor.parameters(), before, strict=True))
            .sqrt()
            .item()
        )
        rows.append(
            {
                "adam": adam,
                "lr": lr,
                "updates": k,
                "actor_weight_change_l2": round(moved, 4),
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
