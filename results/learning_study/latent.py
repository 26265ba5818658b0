"""Experiment harness: backbone from a checkpoint, fresh latent stage with config overrides, offline
goal-sensitivity diagnostics and direct env evaluation."""
import argparse
import json
import os
import time

import numpy as np
import torch
from lerobot.configs.policies import PreTrainedConfig
from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
from safetensors.torch import load_file

from lerobot_flap.modeling_flap import FLAPPolicy

p = argparse.ArgumentParser()
p.add_argument("ckpt"); p.add_argument("repo"); p.add_argument("root")
p.add_argument("--steps", type=int, default=6000); p.add_argument("--bs", type=int, default=64)
p.add_argument("--set", nargs="*", default=[]); p.add_argument("--eval", type=int, default=5)
p.add_argument("--tasks", default="drawer-open-v3,drawer-close-v3,button-press-v3,push-v3,reach-v3")
p.add_argument("--camera", default="corner"); p.add_argument("--ep_len", type=int, default=150)
p.add_argument("--appearance", type=int, default=-1); p.add_argument("--save", default=None)
p.add_argument("--seed", type=int, default=0); p.add_argument("--terms", default=None)
p.add_argument("--no_sample", action="store_true")
p.add_argument("--state", action="store_true", help="pi also reads the standardized observation.state")
a = p.parse_args()
if a.no_sample:
    import lerobot_flap.latent_update as U
    U._sample = lambda mu, log_std: mu
torch.manual_seed(a.seed)
cfg = PreTrainedConfig.from_pretrained(a.ckpt)
for kv in a.set:
    k, v = kv.split("=", 1); obj = cfg; parts = k.split(".")
    for q in parts[:-1]: obj = getattr(obj, q)
    old = getattr(obj, parts[-1]); v = json.loads(v) if not isinstance(old, str) else v
    setattr(obj, parts[-1], v)
meta = LeRobotDatasetMetadata(a.repo, root=a.root)
pol = FLAPPolicy(cfg, dataset_meta=meta)
sd = load_file(os.path.join(a.ckpt, "model.safetensors"))
pol.load_state_dict({k: v for k, v in sd.items() if k.startswith("backbone.")}, strict=False)
pol.num_updates.fill_(cfg.backbone.steps)
pol.train()
# --- --state: the actor also reads the standardized proprioceptive state (what --policy.use_state became) ---
from lerobot_flap.nets.mlp import mlp


class StateActor(torch.nn.Module):
    def __init__(self, base, zd, ad, sd, hidden):
        super().__init__(); self.net = mlp(2 * zd + sd, hidden, ad); self.log_std = base.log_std
        self.min_log_std, self.max_log_std = base.min_log_std, base.max_log_std; self.state = None
    def forward(self, z, zg, state=None):  # the state is set on the module (self.state), not passed
        s = self.state.expand(z.shape[0], -1) if self.state.shape[0] == 1 else self.state
        mean = torch.tanh(self.net(torch.cat([z, zg, s.to(z)], -1)))
        std = self.log_std.clamp(self.min_log_std, self.max_log_std).exp().expand_as(mean)
        return torch.distributions.Normal(mean, std)
USE_STATE = a.state
if USE_STATE:
    sst = meta.stats["observation.state"]; s_mu, s_sd = torch.tensor(sst["mean"]).float(), torch.tensor(sst["std"]).float() + 1e-3
    states = torch.tensor(np.stack(pol._frames.table.column("observation.state").to_numpy(zero_copy_only=False)), dtype=torch.float32)
    states = (states - s_mu) / s_sd
    pol.actor = StateActor(pol.actor, cfg.encoder.latent_dim, 4, 4, cfg.iql.hidden_dims)
table = pol._frames.table
acts = torch.tensor(np.stack(table.column("action").to_numpy(zero_copy_only=False)), dtype=torch.float32)
st = meta.stats["action"]; lo, hi = torch.tensor(st["min"]).float(), torch.tensor(st["max"]).float()
norm = lambda x: 2 * (x - lo) / (hi - lo + 1e-8) - 1
unnorm = lambda x: (x + 1) / 2 * (hi - lo + 1e-8) + lo
cache = pol.feature_cache()
end = cache.episode_end
valid = torch.nonzero(torch.arange(len(end)) + 1 < end).squeeze(1)
opt = cfg.get_optimizer_preset().build(pol.get_optim_params())
t0 = time.time(); g = torch.Generator().manual_seed(a.seed)
hist = []
for step in range(a.steps):
    idx = valid[torch.randint(len(valid), (a.bs,), generator=g)]
    if USE_STATE: pol.actor.state = states[idx]
    if a.terms:
        from lerobot_flap.latent_update import latent_stage_terms
        terms, info = latent_stage_terms(pol, pol._latent_batch({"index": idx, "action": norm(acts[idx])}))
        loss = sum(terms[k] for k in a.terms.split(","))
    else:
        loss, info = pol.forward({"index": idx, "action": norm(acts[idx])})
    opt.zero_grad(); loss.backward(); opt.step(); pol.update()
    if step % 1000 == 0 or step == a.steps - 1:
        keys = ["encoder/std_mean", "actor/adv_weight", "actor/log_prob", "encoder/kl", "value/v_mean", "critic/q_mean", "affordance/recon"]
        print(step, f"{time.time()-t0:.0f}s", {k: round(info[k], 3) for k in keys if k in info}, flush=True)
pol.eval()
# --- offline diagnostics -----------------------------------------------------------------------
recs = [json.loads(l) for l in open(f"{a.root}/meta/flap_episodes.jsonl")]
eps = meta.episodes
with torch.no_grad():
    feats = pol.backbone.features_from_codes(cache.codes)
    mu = pol.encoder(feats)[0]
    kl_dim = None
    res = {}
    for task in ([] if USE_STATE else sorted({r["task"] for r in recs})):
        ids = [i for i, r in enumerate(recs) if r["task"] == task][:10]
        right, wrong, dif = [], [], []
        for ep in ids:
            s, e = eps["dataset_from_index"][ep], eps["dataset_to_index"][ep]
            t = torch.arange(s, e - 21); gi = t + 20
            mr = pol.actor(mu[t], mu[gi]).mean; mw = pol.actor(mu[t], mu[gi.roll(37)]).mean
            cos = torch.nn.functional.cosine_similarity
            da = norm(acts[t])[:, :3]
            right.append(cos(mr[:, :3], da, dim=-1).mean().item()); wrong.append(cos(mw[:, :3], da, dim=-1).mean().item())
            dif.append((mr - mw).norm(dim=-1).mean().item())
        res[task] = (np.mean(right), np.mean(wrong), np.mean(dif))
        print(f"{task}: cos right {res[task][0]:.3f} wrong {res[task][1]:.3f} |da| {res[task][2]:.3f}")
    step = (mu[valid + 1] - mu[valid]).norm(dim=-1).mean().item()
    print(f"latent step {step:.3f}, |mu| {mu.norm(dim=-1).mean():.2f}")
if a.save and not USE_STATE: pol.save_pretrained(a.save)
# --- direct env eval ---------------------------------------------------------------------------
if a.eval:
    from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv
    tot = []
    for task in a.tasks.split(","):
        env = GoalMetaWorldEnv(task, a.camera, cfg.image_size, a.ep_len, appearance=a.appearance)
        succ = 0
        for i in range(a.eval):
            obs, _ = env.reset(seed=50_000 + i)
            goal = torch.from_numpy(obs["pixels"]["goal"]).permute(2, 0, 1)[None].float() / 255
            pol.reset()
            for t in range(a.ep_len):
                img = torch.from_numpy(obs["pixels"]["image"]).permute(2, 0, 1)[None].float() / 255
                if USE_STATE: pol.actor.state = ((torch.from_numpy(obs['agent_pos']).float() - s_mu) / s_sd)[None]
                with torch.no_grad():
                    act = pol.select_action({cfg.image_key: img, "observation.images.goal": goal})
                if i == 0 and task == "drawer-open-v3" and t % 10 == 0: print("  t", t, "hand", np.round(obs["agent_pos"][:3], 3), "act", np.round(unnorm(act[0]).numpy(), 2))
                obs, r, term, trunc, info = env.step(unnorm(act[0]).numpy())
                if info["is_success"]:
                    succ += 1; break
        env.close()
        print(f"EVAL {task}: {succ}/{a.eval}", flush=True); tot.append(succ / a.eval)
    print(f"EVAL mean {np.mean(tot):.2f}")
