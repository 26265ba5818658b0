"""The whole latent-stage update of FLAP in one function: encoder (VIB), IQL and the affordance CVAE.

Used by offline pre-training (``train_encoder=True``) and by online fine-tuning (encoder and affordance
frozen). One optimizer takes one step on the sum of the losses, so each loss sees the others' networks
only through the stop-gradients written here:

1. V(z_s, z_g) regresses the expectile of the *target* twin Q (IQL Eq. 5); Q_target is not trained.
2. pi(a | z_s, z_g) is weighted by exp(A / beta) with A = Q_target - V, both detached (IQL Eq. 7).
3. Q_1, Q_2 regress r + gamma (1 - done) V(z_s', z_g), V detached (IQL Eq. 6).
4. The target Qs follow Q by Polyak averaging, after the optimizer step (``FLAPPolicy.update``).
5. The VIB encoder is trained by all three RL losses plus alpha * KL on z_t and z_g (paper Eq. 2);
   s_{t+1} and s_{t+dt} are encoded without gradient, as bootstrap and affordance targets.
6. The affordance CVAE sees detached latents only (paper Eq. 3): it never shapes the encoder.

In IQL's reference (separate optimizers) the actor reads the V updated a moment earlier; here all
losses read the same parameters, so the actor's V is one step older. The dependencies are the same.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from . import losses
from .configuration_flap import FLAPConfig


@dataclass
class LatentBatch:
    """A batch in the backbone's feature space. ``F`` = ``config.feature_dim``.

    feats: (4, B, F) VQ-VAE features of s_t, the goal g, s_{t+1} and s_{t+dt}; the first two are
        encoded with gradients (they feed Q, V, pi and the VIB term), the last two only as targets.
    action: (B, A) normalized dataset actions; reward, done: (B,) from the relabeled goal.
    mask: (B,) valid transitions; affordance_mask: (B,) pairs (s_t, s_{t+dt}) inside one episode.
    state: (B, S) standardized proprioceptive state of s_t, which pi reads (``policy.use_state``), or None.
    """

    feats: Tensor
    action: Tensor
    reward: Tensor
    done: Tensor
    mask: Tensor
    affordance_mask: Tensor
    state: Tensor | None = None


def _sample(mu: Tensor, log_std: Tensor) -> Tensor:
    return mu + log_std.exp() * torch.randn_like(mu)


def clamp_value_target(target: Tensor, cfg: FLAPConfig) -> Tensor:
    """V and Q targets clamped to the range a -1-per-step return can take, [-1/(1-gamma), 0], when
    ``iql.clamp_value_targets`` is on (released code); unchanged otherwise."""
    if not cfg.iql.clamp_value_targets:
        return target
    return target.clamp(-1.0 / (1.0 - cfg.iql.discount), 0.0)


def latent_stage_losses(policy, batch: LatentBatch, cfg: FLAPConfig, *, pretraining: bool = True):
    """Sum of FLAP's latent-stage losses for ``policy`` (a FLAPPolicy) and the info dict."""
    terms, info = latent_stage_terms(policy, batch, cfg, pretraining=pretraining)
    return sum(terms.values()), info


def latent_stage_terms(policy, batch: LatentBatch, cfg: FLAPConfig, *, pretraining: bool = True):
    """FLAP's latent-stage losses by name (``value``, ``actor``, ``critic``, ``vib``, ``affordance``).

    ``pretraining=False`` (online fine-tuning) freezes the representation: the encoder's outputs are
    detached and the VIB and affordance losses are left out, so only Q, V and pi learn.
    """
    with torch.set_grad_enabled(pretraining and torch.is_grad_enabled()):
        mu, log_std = policy.encoder(batch.feats[:2])  # (2, B, Z): s_t and g
    with torch.no_grad():
        mu_t, log_std_t = policy.encoder(batch.feats[2:])  # (2, B, Z): s_{t+1} and s_{t+dt}, targets only
    z = _sample(mu, log_std)
    z_s, z_goal = z[0], z[1]
    if cfg.encoder.use_mean_for_targets:
        z_next_t, z_goal_t = mu_t[0], mu[1].detach()
    else:
        z_next_t, z_goal_t = _sample(mu_t[0], log_std_t[0]), z_goal.detach()
    actor_input = (mu[0], mu[1]) if cfg.iql.actor_reads_mean else (z_s, z_goal)
    terms, info = iql_terms(policy, cfg, z_s=z_s, z_goal=z_goal, z_next_target=z_next_t, z_goal_target=z_goal_t,
                            action=batch.action, reward=batch.reward, done=batch.done, mask=batch.mask,
                            actor_input=actor_input, state=batch.state)
    if not pretraining:
        return terms, info

    # 5. The information bottleneck on the encodings of s_t and g (paper Eq. 2).
    loss_vib, info_vib = losses.vib_loss(mu, log_std, alpha=cfg.encoder.vib_alpha)

    # 6. The affordance CVAE on detached latents: z ~ phi(z|s_t), target phi(z'|s_{t+dt}).
    z_anchor, mu_future, log_std_future = z_s.detach(), mu_t[1], log_std_t[1]
    u_mu, u_log_std = policy.affordance.encode(z_anchor, _sample(mu_future, log_std_future))
    pred_mu, pred_log_std = policy.affordance.decode(z_anchor, _sample(u_mu, u_log_std))
    loss_aff, info_aff = losses.affordance_loss(
        pred_mu, pred_log_std, mu_future, log_std_future, u_mu, u_log_std,
        beta=cfg.affordance.beta, mask=batch.affordance_mask,
    )

    info.update(info_vib | info_aff)
    terms |= {"vib": loss_vib, "affordance": loss_aff}
    if policy.planning_value is not None:
        terms["planning_value"], info_p = planning_value_loss(policy, cfg, z_s.detach(), z_goal.detach(), batch.action)
        info.update(info_p)
    return terms, info


def planning_value_loss(policy, cfg: FLAPConfig, z_s: Tensor, z_goal: Tensor, action: Tensor):
    """The released code's planning value V_p (``planner.separate_value``): the expectile regression of V on
    the relabeled goals, plus each state paired with another sample's goal, pushed below ``negative_value``
    so that the planner's value-range penalty rejects unrelated subgoals. Latents are detached (B, Z)."""
    with torch.no_grad():
        q_target = clamp_value_target(torch.minimum(*policy.critic_target(z_s, z_goal, action)), cfg)
    loss_pos, _ = losses.value_loss(policy.planning_value(z_s, z_goal), q_target, expectile=cfg.iql.expectile)
    v_neg = policy.planning_value(z_s, z_goal.roll(1, dims=0))
    loss_neg = (v_neg - cfg.planner.negative_value).clamp_min(0).pow(2).mean()
    return loss_pos + loss_neg, {"planning_value/loss": (loss_pos + loss_neg).item(),
                                 "planning_value/v_negative": v_neg.mean().item()}


def iql_terms(policy, cfg: FLAPConfig, *, z_s: Tensor, z_goal: Tensor, z_next_target: Tensor, z_goal_target: Tensor,
              action: Tensor, reward: Tensor, done: Tensor, mask: Tensor | None = None,
              actor_input: tuple[Tensor, Tensor] | None = None, state: Tensor | None = None):
    """Goal-conditioned IQL on latents (steps 1-3 of the module doc). ``z_s, z_goal``: (B, Z) inputs of Q, V
    and pi (with gradients when the encoder trains); ``z_next_target, z_goal_target``: (B, Z) for the
    bootstrap, detached; ``action``: (B, A); ``reward, done, mask``: (B,); ``actor_input``: the (z_s, z_g)
    pi reads, when not the same as Q and V's (``iql.actor_reads_mean``); ``state``: (B, S) what pi also
    reads with ``policy.use_state`` (Q and V do not: the planner scores subgoals, which have no state).
    """
    iql = cfg.iql

    # 1. V <- expectile of the target Q at the dataset action.
    with torch.no_grad():
        q_target = clamp_value_target(torch.minimum(*policy.critic_target(z_s.detach(), z_goal.detach(), action)), cfg)
    v = policy.value(z_s, z_goal)
    loss_v, info = losses.value_loss(v, q_target, expectile=iql.expectile, mask=mask)

    # 2. pi <- AWR with A = Q_target - V (no gradient through the weights).
    advantage = q_target - v.detach()
    log_prob = policy.actor(*(actor_input or (z_s, z_goal)), state).log_prob(action).sum(-1)
    loss_pi, info_pi = losses.awr_actor_loss(
        log_prob, advantage, beta=iql.awr_beta, max_weight=iql.awr_max_weight, mask=mask
    )

    # 3. Q <- r + gamma (1 - done) V(s', g), the bootstrap from the (detached) value net.
    with torch.no_grad():
        v_next = policy.value(z_next_target, z_goal_target)
        td_target = clamp_value_target(reward + iql.discount * (1.0 - done) * v_next, cfg)
    q1, q2 = policy.critic(z_s, z_goal, action)
    loss_q, info_q = losses.critic_loss(q1, q2, td_target, mask=mask)

    info.update(info_pi | info_q)
    info["reward/reached"] = (reward == 0).float().mean().item()
    info.update(goal_use(policy, z_s=z_s.detach(), z_goal=z_goal.detach(), z_next=z_next_target, state=state))
    return {"value": loss_v, "actor": loss_pi, "critic": loss_q}, info


@torch.no_grad()
def goal_use(policy, *, z_s: Tensor, z_goal: Tensor, z_next: Tensor, state: Tensor | None = None) -> dict[str, float]:
    """Does the actor use the goal, and does V rank goals? Logged every step (B, Z inputs, detached):

    ``actor/goal_sensitivity``: mean L2 change of pi's mean action when each sample's goal is swapped for
    another sample's (0: the actor ignores the goal; a state-only policy scores 0);
    ``value/next_minus_other``: mean V(s, s_{t+1}) - V(s, another sample's goal), positive when V ranks the
    reachable next frame above an unrelated goal (what the planner's value range relies on).
    """
    other = z_goal.roll(1, dims=0)
    mean, mean_other = policy.actor(z_s, z_goal, state).mean, policy.actor(z_s, other, state).mean
    v_next, v_other = policy.value(z_s, z_next), policy.value(z_s, other)
    return {"actor/goal_sensitivity": (mean - mean_other).norm(dim=-1).mean().item(),
            "value/next_minus_other": (v_next - v_other).mean().item()}

