"""The affordance CVAE retrained alone on a checkpoint's frozen encoder, with the paper's loss KL(m(z'|z,u)
|| phi(z'|s')) and with the released code's squared error to mu' (same nets, 8k steps, 200 training episodes),
and the checkpoint's own, scored on 40 other episodes (mu latents, pairs dt apart): the error of the
prediction with the posterior code, with u = 0, the best of 64 prior codes, and how far a prior sample and a
4-step recursive rollout (the planner's inner loop) land from the nearest real frame (affordance_loss.txt).
Usage:
    .venv/bin/python results/tabletop_lift/affordance_loss.py CKPT DATA_ROOT REPO_ID 200 8000
"""

import os
import sys
import time

import numpy as np
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_flap import losses
from lerobot_flap.inspection.episodes import encode_episode, load_flap
from lerobot_flap.nets.affordance import AffordanceCVAE

torch.set_num_threads(1)
ckpt, root, repo, n_train, steps = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5])
policy, _ = load_flap(ckpt)
ds = LeRobotDataset(repo, root=root)
dt = policy.config.affordance.dt
n_ep = ds.meta.total_episodes
rng = np.random.default_rng(0)
order = rng.permutation(n_ep)
train_eps, test_eps = order[:n_train], order[n_train : n_train + 40]
t0 = time.time()


def encode(eps):
    out = []
    with torch.no_grad():
        for ep in eps:
            _, mu, feats = encode_episode(policy, ds, int(ep))
            _, log_std = policy.encoder(feats)
            out.append((mu, log_std))
    return out


cache = f"/tmp/aff_latents_{n_train}_{ckpt.strip('/').split('/')[-2]}.pt"
if os.path.exists(cache):
    train, test = torch.load(cache)
else:
    train, test = encode(train_eps), encode(test_eps)
    torch.save((train, test), cache)
print(f"encoded {len(train)}+{len(test)} episodes in {time.time() - t0:.0f} s", flush=True)


def pairs(eps):
    z0, s0 = torch.cat([m[:-dt] for m, _ in eps]), torch.cat([s[:-dt] for _, s in eps])
    z1, s1 = torch.cat([m[dt:] for m, _ in eps]), torch.cat([s[dt:] for _, s in eps])
    return z0, s0, z1, s1


tr, te = pairs(train), pairs(test)
all_test_mu = torch.cat([m for m, _ in test])


def evaluate(aff, name):
    z0, _, z1, _ = te
    with torch.no_grad():
        u_mu, _ = aff.encode(z0, z1)
        post = (aff.decode(z0, u_mu)[0] - z1).norm(dim=-1).mean()
        zero = (aff.decode(z0, torch.zeros_like(u_mu))[0] - z1).norm(dim=-1).mean()
        prior = [(aff.decode(z0, torch.randn_like(u_mu))[0] - z1).norm(dim=-1) for _ in range(64)]
        best = torch.stack(prior).min(0).values.mean()
        samp = aff.decode(z0, torch.randn_like(u_mu))[0]
        off = torch.cat([torch.cdist(c, all_test_mu).min(1).values for c in samp.split(2000)]).mean()
        # 4-step recursive rollouts: distance of the 4th proposal to the nearest real frame
        z = z0[:2000]
        for _ in range(4):
            z = aff.decode(z, torch.randn(len(z), aff.u_dim))[0]
        off4 = torch.cdist(z, all_test_mu).min(1).values.mean()
    stay = (z1 - z0).norm(dim=-1).mean()
    print(
        f"{name:>12}: stay {stay:.2f} posterior {post:.2f} u=0 {zero:.2f} best-of-64 prior {best:.2f} "
        f"prior sample to nearest frame {off:.2f}, 4th recursive {off4:.2f}",
        flush=True,
    )


evaluate(policy.affordance, "checkpoint")
cfg = policy.config.affordance
for loss_name in ["kl", "mse"]:
    torch.manual_seed(0)
    aff = AffordanceCVAE(tr[0].shape[1], cfg)
    opt = torch.optim.Adam(aff.parameters(), lr=3e-4)
    z0a, s0a, z1a, s1a = tr
    t0 = time.time()
    for step in range(steps):
        i = torch.randint(len(z0a), (256,))
        za = z0a[i] + s0a[i].exp() * torch.randn_like(z0a[i])
        zb = z1a[i] + s1a[i].exp() * torch.randn_like(z1a[i])
        u_mu, u_ls = aff.encode(za, zb)
        u = u_mu + u_ls.exp() * torch.randn_like(u_mu)
        p_mu, p_ls = aff.decode(za, u)
        if loss_name == "kl":
            loss, _ = losses.affordance_loss(p_mu, p_ls, z1a[i], s1a[i], u_mu, u_ls, beta=cfg.beta)
        else:
            kl = losses.standard_normal_kl(u_mu, u_ls).mean()
            loss = (p_mu - z1a[i]).pow(2).mean(-1).mean() + cfg.beta * kl
        opt.zero_grad()
        loss.backward()
        opt.step()
        if (step + 1) % (steps // 4) == 0:
            print(
                f"  {loss_name} step {step + 1} loss {loss.item():.3f} ({time.time() - t0:.0f} s)", flush=True
            )
    evaluate(aff, loss_name)
