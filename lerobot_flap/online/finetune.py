"""The online fine-tuning loop of FLAP (paper Sec. 3.3, appendix B).

Given a pre-trained checkpoint and only a goal image per episode, it alternates:

1. collect ``n_envs`` episodes in a vector of envs: at each reset the planner plans subgoals from the
   observation and the goal image, and the policy (sampling from pi) pursues them with switching as in
   ``lerobot-eval``; every frame's VQ-VAE codes, action and commanded subgoal go to the replay buffer;
2. take gradient steps on Q, V and pi only (the encoder, backbone and affordance model are frozen), on
   batches mixing offline frames (goals relabeled as in pre-training) and online frames (next / future /
   commanded goals), with the reward 0 if cos(mu_{s'}, z_g) >= eps else -1;
3. every ``eval_every`` episodes, measure the success rate on a fixed set of seeded episodes.
"""

from __future__ import annotations

import csv
import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from lerobot.envs.utils import preprocess_observation
from lerobot.utils.constants import OBS_STATE
from torch import Tensor

from ..data.relabel import sample_goals, sparse_reward
from ..update import iql_terms
from .buffer import TrajectoryBuffer, sample_online_goals

TRAINED_PREFIXES = ("critic.", "value.", "actor.")  # what fine-tuning updates; the rest stays frozen


def freeze_representation(policy) -> list[torch.nn.Parameter]:
    """Freeze the backbone, encoder and affordance model; return the Q, V and pi parameters to train."""
    trained = []
    for name, p in policy.named_parameters():
        p.requires_grad_(name.startswith(TRAINED_PREFIXES))
        if p.requires_grad:
            trained.append(p)
    return trained


def latent_goal_reached(mu_next: Tensor, goal: Tensor, threshold: float) -> Tensor:
    """The fine-tuning success rule: cos(mu_{s'}, z_g) >= eps, (B, Z) x (B, Z) -> (B,) bool. The reward is
    0 where it holds and -1 elsewhere (the paper's indicator 1{cos < eps} of "not yet reached", negated)."""
    return torch.nn.functional.cosine_similarity(mu_next, goal, dim=-1) >= threshold


def min_max_normalize(actions: Tensor, stats: dict) -> Tensor:
    """LeRobot's MIN_MAX normalization of dataset actions to [-1, 1] (what the preprocessor applies)."""
    lo, hi = torch.as_tensor(stats["action"]["min"]).float(), torch.as_tensor(stats["action"]["max"]).float()
    return (2 * (actions - lo) / (hi - lo).clamp_min(1e-8) - 1).clamp(-1, 1)


@dataclass
class Mixing:
    """How a fine-tuning batch is drawn (see ``FinetuneConfig``)."""

    batch_size: int
    offline_fraction: float
    next_fraction: float
    future_fraction: float
    reward_threshold: float


class FineTuner:
    """Holds the frozen policy, the offline cache, the online buffer and the optimizer of one run."""

    def __init__(self, policy, offline_actions: Tensor, offline_mask: Tensor, mixing: Mixing, lr: float, seed: int,
                 offline_states: Tensor | None = None):
        self.policy, self.mixing = policy, mixing
        self.cache = policy.feature_cache()  # the offline frames' codes (built once; the backbone is frozen)
        self.offline_actions = offline_actions  # (N, A), normalized
        self.offline_states = offline_states  # (N, S), standardized, when the actor reads the state
        self.offline_index = torch.nonzero(offline_mask).squeeze(1)  # frames of the selected episodes with a successor
        cfg = policy.config
        if cfg.use_state and offline_states is None:
            raise ValueError("policy.use_state: pass the offline frames' standardized states (offline_states).")
        self.buffer = TrajectoryBuffer(cfg.grid_size, cfg.action_dim, cfg.encoder.latent_dim, state_dim=cfg.state_dim)
        self.optimizer = torch.optim.Adam(freeze_representation(policy), lr=lr, foreach=True)
        self.generator = torch.Generator().manual_seed(seed)  # batches and relabeling
        self.explore_generator = torch.Generator(device=policy.num_updates.device).manual_seed(seed + 1)

    # --- one gradient step ---------------------------------------------------------------------------

    def _encode(self, codes: Tensor) -> tuple[Tensor, Tensor]:
        with torch.no_grad():
            return self.policy.encoder(self.policy.backbone.features_from_codes(codes))

    def sample_batch(self) -> tuple[Tensor, Tensor, Tensor, Tensor, Tensor]:
        """Frame indices of a mixed batch: offline ``(t, goal)``, online ``(t, goal)`` and the online
        samples whose goal is the commanded one. Online samples start once the buffer has a transition."""
        m, g = self.mixing, self.generator
        n_on = 0 if self.buffer.num_transitions == 0 else int(round(m.batch_size * (1 - m.offline_fraction)))
        n_off = m.batch_size - n_on
        off = self.offline_index[torch.randint(len(self.offline_index), (n_off,), generator=g)]
        off_goal = sample_goals(off, self.cache.episode_end, next_state_fraction=m.next_fraction, generator=g)
        on = self.buffer.sample_transitions(n_on, g) if n_on else torch.zeros(0, dtype=torch.long)
        on_goal, commanded = sample_online_goals(on, self.buffer.episode_end, next_fraction=m.next_fraction,
                                                 future_fraction=m.future_fraction, generator=g)
        return off, off_goal, on, on_goal, commanded

    def update(self) -> dict:
        """One gradient step of Q, V and pi on a mixed batch; the target Qs follow by Polyak averaging."""
        m, policy, device = self.mixing, self.policy, self.policy.num_updates.device
        off, off_goal, on, on_goal, commanded = self.sample_batch()
        n_off = len(off)
        codes = torch.cat([
            self.cache.codes[torch.stack([off, off + 1, off_goal])],
            self.buffer.codes[torch.stack([on, on + 1, on_goal])],
        ], dim=1).to(device)  # (3, B, h, w): s_t, s_{t+1}, g
        mu, log_std = self._encode(codes)
        z = mu + log_std.exp() * torch.randn(mu.shape, generator=self.explore_generator, device=device)
        goal_mu, goal_z = mu[2], z[2]
        cmd = torch.cat([torch.zeros(n_off, dtype=torch.bool), commanded]).to(device)
        stored = torch.cat([torch.zeros(n_off, mu.shape[-1]), self.buffer.goals[on]]).to(device)
        goal_mu = torch.where(cmd[:, None], stored, goal_mu)
        goal_z = torch.where(cmd[:, None], stored, goal_z)
        action = torch.cat([self.offline_actions[off], self.buffer.actions[on]]).to(device)
        state = None
        if policy.config.use_state:
            state = torch.cat([self.offline_states[off], self.buffer.states[on]]).to(device)
        reached = latent_goal_reached(mu[1], goal_mu, m.reward_threshold)
        terms, info = iql_terms(policy, policy.config, z_s=z[0], z_goal=goal_z, z_next_target=mu[1],
                                z_goal_target=goal_mu, action=action, reward=sparse_reward(reached),
                                done=reached.float(), state=state)
        loss = sum(terms.values())
        self.optimizer.zero_grad()
        loss.backward()
        self.optimizer.step()
        policy.update()  # Polyak-averages the target Qs
        info["loss"] = loss.item()
        return info

    # --- episodes ------------------------------------------------------------------------------------

    @torch.no_grad()
    def run_episodes(self, vec_env, preprocessor, postprocessor, seeds: list[int], *, explore: bool,
                     record: bool) -> tuple[list[bool], int, dict]:
        """Run one episode in each env of ``vec_env`` (seeded); returns successes, env steps and timings."""
        policy, n = self.policy, vec_env.num_envs
        timing = {"env_s": 0.0, "policy_s": 0.0}
        t0 = time.perf_counter()
        obs, _ = vec_env.reset(seed=seeds)
        timing["env_s"] += time.perf_counter() - t0
        policy.reset()
        frames, states = [[] for _ in range(n)], [[] for _ in range(n)]
        actions, goals = [[] for _ in range(n)], [[] for _ in range(n)]
        ended, closed = np.zeros(n, bool), np.zeros(n, bool)
        success = np.zeros(n, bool)
        steps = 0
        while True:
            t0 = time.perf_counter()
            batch = preprocessor(preprocess_observation(obs))
            action, codes, target = policy.act(batch, explore=explore, generator=self.explore_generator)
            timing["policy_s"] += time.perf_counter() - t0
            for e in range(n):
                if closed[e]:
                    continue
                frames[e].append(codes[e].cpu())
                if policy.config.use_state:
                    states[e].append(batch[OBS_STATE][e].cpu())
                if ended[e]:
                    closed[e] = True  # its final observation is recorded
                else:
                    actions[e].append(action[e].cpu())
                    goals[e].append(target[e].cpu())
            if closed.all():
                break
            t0 = time.perf_counter()
            obs, _, terminated, truncated, info = vec_env.step(postprocessor(action).cpu().numpy())
            timing["env_s"] += time.perf_counter() - t0
            just = ~ended & (terminated | truncated)
            success |= ~ended & np.asarray(info.get("is_success", np.zeros(n, bool)), bool)
            steps += int((~ended).sum())
            ended |= just
        if record:
            for e in range(n):
                self.buffer.add(torch.stack(frames[e]), torch.stack(actions[e]), torch.stack(goals[e]),
                                torch.stack(states[e]) if policy.config.use_state else None)
        return success.tolist(), steps, timing

    # --- state ---------------------------------------------------------------------------------------

    def state_dict(self) -> dict:
        return {"buffer": self.buffer.state_dict(), "optimizer": self.optimizer.state_dict(),
                "generator": self.generator.get_state(), "explore_generator": self.explore_generator.get_state()}

    def load_state_dict(self, state: dict) -> None:
        self.buffer.load_state_dict(state["buffer"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.generator.set_state(state["generator"])
        self.explore_generator.set_state(state["explore_generator"])


def write_log(rows: list[dict], output_dir: Path) -> None:
    """``finetune_log.csv`` / ``.json`` and the success curve ``success_curve.png``."""
    if not rows:
        return
    with open(output_dir / "finetune_log.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    (output_dir / "finetune_log.json").write_text(json.dumps(rows, indent=1))
    plot_curves([rows], output_dir / "success_curve.png", labels=[output_dir.name])


def plot_curves(runs: list[list[dict]], path: Path, labels: list[str] | None = None) -> None:
    """Success rate against online episodes; with several runs, their mean and the shaded std (paper Fig. 4)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    episodes = [r["online_episodes"] for r in runs[0]]
    n = min(len(r) for r in runs)
    rates = np.array([[row["success_rate"] for row in r[:n]] for r in runs]) * 100
    mean = rates.mean(0)
    ax.plot(episodes[:n], mean, "-o", ms=3, label=labels[0] if labels and len(runs) == 1 else f"mean of {len(runs)} runs")
    if len(runs) > 1:
        std = rates.std(0)
        ax.fill_between(episodes[:n], mean - std, mean + std, alpha=0.25)
    ax.set(xlabel="online episodes", ylabel="success rate (%)", ylim=(-2, 102), title="FLAP online fine-tuning")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    logging.info(f"wrote {path}")


