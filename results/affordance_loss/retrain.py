"""Retrain FLAP's affordance CVAE alone on a frozen checkpoint's latents (in pre-training it sees detached latents
only and has its own parameters, so nothing else would change) with another error and KL weight; measure what
the planner samples: codes u ~ N(0, I) decoded from 1000 held-out (z_t, z_{t+dt}) pairs (the last 10% of
frames). VARIANT is ERROR:BETA, ERROR one of kl, smooth_l1 (lerobot_flap.losses.affordance_loss, as
--policy.affordance.recon) or squared (squared error of the means, summed). Usage (repository root):
    .venv/bin/python results/affordance_loss/retrain.py CKPT REPO_ID DATA_ROOT OUT STEPS VARIANT...
Writes OUT/latents.pt (mu_z, log_std of every frame; reused) and OUT/aff_ERROR_BETA.pt per variant."""
import sys, time, json
import torch
torch.set_num_threads(1)
from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
from lerobot_flap.inspection.episodes import load_flap
from lerobot_flap.data.offline import OfflineFrames
from lerobot_flap.data.feature_cache import build_feature_cache
from lerobot_flap.nets.affordance import AffordanceCVAE
from lerobot_flap import losses
from lerobot_flap.configuration_flap import AffordanceConfig

ckpt, repo_id, root, out = sys.argv[1:5]
steps, variants = int(sys.argv[5]), sys.argv[6:]
torch.manual_seed(0)
policy, _ = load_flap(ckpt); dt = policy.config.affordance.dt
lat = f"{out}/latents.pt"
try:
    mu, ls, end = torch.load(lat)
except FileNotFoundError:
    frames = OfflineFrames(LeRobotDatasetMetadata(repo_id, root=root))
    cache = build_feature_cache(policy.backbone, frames.table, frames.episode_end, image_key=policy.config.image_key,
                                image_size=policy.config.image_size, device="cpu")
    mus, lss = [], []
    with torch.no_grad():
        for c in cache.codes.split(4096):
            m, l = policy.encoder(policy.backbone.features_from_codes(c.long()))[:2]
            mus.append(m); lss.append(l)
    mu, ls, end = torch.cat(mus), torch.cat(lss), cache.episode_end
    torch.save((mu, ls, end), lat)
n = len(mu); idx = torch.arange(n); valid = idx + dt < end
split = int(0.9 * n)
train_i = idx[valid & (idx < split)]; test_i = idx[valid & (idx >= split) & (end <= n)]
test_i = test_i[torch.randperm(len(test_i))[:1000]]
refs = mu[split::2]
def evaluate(aff):
    a, b = mu[test_i], mu[test_i + dt]
    with torch.no_grad():
        um, uls = aff.encode(a, b); post = aff.decode(a, um)[0]
        u = torch.randn(32, *um.shape)
        prior = aff.decode(a.expand(32, *a.shape), u)[0]  # (32, B, Z)
        err = (prior - b).norm(dim=-1)
        nn = torch.cdist(prior[0], refs).min(1).values.mean()
        r = aff.rollout(a[:200], torch.randn(200, 1, 4, aff.u_dim))[:, 0]  # 4-step chains
        nn4 = torch.cdist(r[:, -1], refs).min(1).values.mean()
    return dict(step=float((b - a).norm(dim=1).mean()), post_err=float((post - b).norm(dim=1).mean()),
                prior_err=float(err[0].mean()), best32_err=float(err.min(0).values.mean()), prior_nn=float(nn),
                chain4_nn=float(nn4), u_agg_std=[round(float(s), 2) for s in um.std(0)])
print("checkpoint's own:", json.dumps(evaluate(policy.affordance)), flush=True)
for v in variants:
    kind, beta = v.split(":"); beta = float(beta)
    cfg = AffordanceConfig(**{**policy.config.affordance.__dict__, "beta": beta})
    aff = AffordanceCVAE(mu.shape[1], cfg); opt = torch.optim.Adam(aff.parameters(), 3e-4)
    start = time.time()
    for s in range(steps):
        i = train_i[torch.randint(len(train_i), (256,))]
        za = mu[i] + ls[i].exp() * torch.randn_like(mu[i])  # z ~ phi(z | s_t), as in training
        tm, tl = mu[i + dt], ls[i + dt]
        um, uls = aff.encode(za, tm + tl.exp() * torch.randn_like(tm))
        pm, pl = aff.decode(za, um + uls.exp() * torch.randn_like(um))
        if kind in ("kl", "smooth_l1"):
            loss, info = losses.affordance_loss(pm, pl, tm, tl, um, uls, beta=beta, recon=kind)
            recon, kl_u = torch.tensor(info["affordance/recon"]), torch.tensor(info["affordance/kl"])
        else:  # "squared": squared error to the target's mean
            kl_u = losses.standard_normal_kl(um, uls).mean()
            recon = (pm - tm).pow(2).sum(-1).mean()
            loss = recon + beta * kl_u
        opt.zero_grad(); loss.backward(); opt.step()
    print(f"{v}: {steps} steps {time.time()-start:.0f}s recon {recon.item():.1f} kl {kl_u.item():.1f}", json.dumps(evaluate(aff)), flush=True)
    torch.save(aff.state_dict(), f"{out}/aff_{kind}_{beta:g}.pt")
