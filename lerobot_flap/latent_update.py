"""FLAP's latent-stage update in one place: the VIB encoder, goal-conditioned IQL and the affordance CVAE.

Pre-training (``FLAPPolicy.forward`` after the backbone stage) takes ``latent_stage_losses``; online
fine-tuning (encoder and affordance frozen) takes ``iql_terms`` alone. One optimizer takes one step on the
sum of the losses, so each loss sees the others' networks only through the stop-gradients written here:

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

from dataclasses import dataclass
from typing import Protocol

import torch
from torch import Tensor

from . import losses
from .configuration_flap import FLAPConfig
from .nets import AffordanceCVAE, GaussianActor, TwinQ, ValueNet, VIBEncoder
from .rewards import cosine_reached, distance_reached, sparse_reward


class LatentNetworks(Protocol):
    """The networks the latent update trains or reads, and their config (``FLAPPolicy`` is one)."""

    config: FLAPConfig
    num_updates: Tensor  # optimizer steps taken, backbone stage included (the VIB warm-up's clock)
    encoder: VIBEncoder
    critic: TwinQ
    critic_target: TwinQ  # Polyak-averaged copy of critic, never trained
    value: ValueNet
    actor: GaussianActor
    affordance: AffordanceCVAE
    planning_value: ValueNet | None  # planner.separate_value (released code)


@dataclass(kw_only=True)
class LatentBatch:
    """A batch in the backbone's feature space, offline or online, built by ``latent_batch``. F = feature_dim.

    feats: (K, B, F) VQ-VAE features of s_t, the goal g, s_{t+1} and (pre-training, K = 4) s_{t+dt}; s_t and g
        are encoded with gradients in pre-training (they feed Q, V, pi and the VIB term), the rest as targets.
    action: (B, A) normalized actions. goal_is_next: (B,) bool, the goal is s_{t+1} (the hindsight reward
    rule).
    mask: (B,) valid transitions; affordance_mask: (B,) pairs (s_t, s_{t+dt}) inside one episode.
    state: (B, S) standardized proprioceptive state of s_t, which pi reads (``policy.use_state``), or None.
    commanded, commanded_goal: online only, (B,) bool and (B, Z): the samples whose goal is the latent subgoal
        the policy was pursuing (stored in the replay buffer) instead of the frame g.
    online: fine-tuning only, (B,) bool: the samples from the replay buffer (the others are offline frames).
    """

    feats: Tensor
    action: Tensor
    goal_is_next: Tensor
    mask: Tensor | None = None
    affordance_mask: Tensor | None = None
    state: Tensor | None = None
    commanded: Tensor | None = None
    commanded_goal: Tensor | None = None
    online: Tensor | None = None


def frame_codes(codes: Tensor, index: Tensor, goal: Tensor, future: Tensor | None = None) -> Tensor:
    """(K, B, h, w) the codes of s_t, g, s_{t+1} (and s_{t+dt}) from a frame table's codes (N, h, w): the
    one order of every latent batch. ``index``, ``goal``, ``future``: (B,) frame indices."""
    rows = [index, goal, index + 1] + ([future] if future is not None else [])
    return codes[torch.stack(rows)]


@torch.no_grad()
def latent_batch(backbone, codes: Tensor, **fields) -> LatentBatch:
    """The ``LatentBatch`` of ``codes`` (K, B, h, w) in ``frame_codes``' order, with the other ``LatentBatch``
    fields; the frozen backbone turns the codes into features."""
    return LatentBatch(feats=backbone.features_from_codes(codes), **fields)


def _sample(mu: Tensor, log_std: Tensor) -> Tensor:
    return mu + log_std.exp() * torch.randn_like(mu)


def clamp_value_target(target: Tensor, cfg: FLAPConfig) -> Tensor:
    """V and Q targets clamped to the range a -1-per-step return can take, [-1/(1-gamma), 0], when
    ``iql.clamp_value_targets`` is on (released code); unchanged otherwise."""
    if not cfg.iql.clamp_value_targets:
        return target
    return target.clamp(-1.0 / (1.0 - cfg.iql.discount), 0.0)


def latent_stage_losses(nets: LatentNetworks, batch: LatentBatch) -> tuple[Tensor, dict]:
    """Sum of FLAP's latent-stage losses and the info dict."""
    terms, info = latent_stage_terms(nets, batch)
    return sum(terms.values()), info


def latent_stage_terms(nets: LatentNetworks, batch: LatentBatch) -> tuple[dict[str, Tensor], dict]:
    """FLAP's latent-stage losses by name (``value``, ``actor``, ``critic``, ``vib``, ``affordance``, and
    ``planning_value`` with ``planner.separate_value``)."""
    cfg = nets.config
    mu, log_std = nets.encoder(batch.feats[:2])  # (2, B, Z): s_t and g
    with torch.no_grad():
        mu_t, log_std_t = nets.encoder(batch.feats[2:4])  # (2, B, Z): s_{t+1} and s_{t+dt}, targets only
    z = _sample(mu, log_std)
    z_s, z_goal = z[0], z[1]
    if cfg.encoder.use_mean_for_targets:
        z_next_t, z_goal_t = mu_t[0], mu[1].detach()
    else:
        z_next_t, z_goal_t = _sample(mu_t[0], log_std_t[0]), z_goal.detach()
    actor_input = (mu[0], mu[1]) if cfg.iql.actor_reads_mean else (z_s, z_goal)
    reached = pretraining_reached(cfg, batch)
    terms, info = iql_terms(
        nets,
        z_s=z_s,
        z_goal=z_goal,
        z_next_target=z_next_t,
        z_goal_target=z_goal_t,
        action=batch.action,
        reward=sparse_reward(reached),
        done=reached.float(),
        mask=batch.mask,
        actor_input=actor_input,
        state=batch.state,
    )

    # 5. The information bottleneck on the encodings of s_t and g (paper Eq. 2).
    alpha = cfg.encoder.alpha_at(nets.num_updates - cfg.backbone.steps)
    loss_vib, info_vib = losses.vib_loss(mu, log_std, alpha=alpha)

    # 6. The affordance CVAE on detached latents: z ~ phi(z|s_t), target phi(z'|s_{t+dt}).
    z_anchor, mu_future, log_std_future = z_s.detach(), mu_t[1], log_std_t[1]
    u_mu, u_log_std = nets.affordance.encode(z_anchor, _sample(mu_future, log_std_future))
    pred_mu, pred_log_std = nets.affordance.decode(z_anchor, _sample(u_mu, u_log_std))
    loss_aff, info_aff = losses.affordance_loss(
        pred_mu,
        pred_log_std,
        mu_future,
        log_std_future,
        u_mu,
        u_log_std,
        beta=cfg.affordance.beta,
        recon=cfg.affordance.recon,
        mask=batch.affordance_mask,
    )

    info.update(info_vib | info_aff)
    terms |= {"vib": loss_vib, "affordance": loss_aff}
    if nets.planning_value is not None:
        terms["planning_value"], info_p = planning_value_loss(
            nets, z_s.detach(), z_goal.detach(), batch.action
        )
        info.update(info_p)
    return terms, info


def pretraining_reached(cfg: FLAPConfig, batch: LatentBatch) -> Tensor:
    """(B,) bool: is the relabeled goal reached at s_{t+1}, by pre-training's rule (``iql.reward_rule``)?"""
    if cfg.iql.reward_rule == "next_frame":
        return batch.goal_is_next
    if cfg.iql.feature_distance_threshold is None:  # FLAPPolicy.feature_cache() sets it from the data
        raise RuntimeError("iql.feature_distance_threshold is unset: it is set when the cache is built")
    return distance_reached(batch.feats[2], batch.feats[1], cfg.iql.feature_distance_threshold)


def finetune_terms(
    nets: LatentNetworks,
    batch: LatentBatch,
    *,
    reward_threshold: float,
    offline_reward: str = "pretraining",
    generator: torch.Generator | None = None,
    anchor: GaussianActor | None = None,
    trust_region: float = 0.0,
) -> tuple[dict[str, Tensor], dict]:
    """Online fine-tuning's losses (``value``, ``actor``, ``critic``): IQL on a frozen representation. z_s and
    z_g are sampled from the frozen encoder (noise from ``generator``) and a commanded sample's goal is its
    stored latent subgoal. The reward of online samples is cos(mu_{s'}, z_g) >= ``reward_threshold`` (paper
    Sec. 3.3); offline samples (``batch.online`` false) keep pre-training's rule with ``offline_reward=
    "pretraining"`` (released code) or take the cosine too with ``"cosine"``. pi is trained on the input
    pre-training gave it (``iql.actor_reads_mean``: mu_z), so fine-tuning does not retrain it on noisy samples
    of the latents it never acts on. With ``anchor`` (the pre-trained pi, frozen) a ``trust_region`` term,
    weight * E[KL(anchor || pi)] on every sample's input, keeps pi's actions near where they began."""
    cfg = nets.config
    with torch.no_grad():
        mu, log_std = nets.encoder(batch.feats[:3])  # (3, B, Z): s_t, g, s_{t+1}
    noise = torch.randn(mu.shape, generator=generator, device=mu.device)
    z = mu + log_std.exp() * noise
    goal_mu, goal_z = mu[1], z[1]
    if batch.commanded is not None:
        commanded = batch.commanded[:, None]
        goal_mu = torch.where(commanded, batch.commanded_goal, goal_mu)
        goal_z = torch.where(commanded, batch.commanded_goal, goal_z)
    actor_input = (mu[0], goal_mu) if cfg.iql.actor_reads_mean else None  # what pi reads when it acts
    reached = cosine_reached(mu[2], goal_mu, reward_threshold)
    if offline_reward == "pretraining" and batch.online is not None:
        reached = torch.where(batch.online, reached, pretraining_reached(cfg, batch))
    terms, info = iql_terms(
        nets,
        z_s=z[0],
        z_goal=goal_z,
        z_next_target=mu[2],
        z_goal_target=goal_mu,
        action=batch.action,
        reward=sparse_reward(reached),
        done=reached.float(),
        mask=batch.mask,
        actor_input=actor_input,
        state=batch.state,
    )
    if anchor is not None:
        inputs = actor_input or (z[0], goal_z)
        kl = torch.distributions.kl_divergence(anchor(*inputs, batch.state), nets.actor(*inputs, batch.state))
        kl = kl.sum(-1).mean()
        terms["trust_region"] = trust_region * kl
        info["actor/kl_to_pretrained"] = kl.item()
    if batch.online is not None and batch.online.any():  # the online reward alone (no buffer yet: none)
        info["reward/reached_online"] = reached[batch.online].float().mean().item()
    return terms, info


def planning_value_loss(nets: LatentNetworks, z_s: Tensor, z_goal: Tensor, action: Tensor):
    """The released code's planning value V_p (``planner.separate_value``): the expectile regression of V on
    the relabeled goals, plus each state paired with another sample's goal, pushed below ``negative_value``
    so that the planner's value-range penalty rejects unrelated subgoals. Latents are detached (B, Z)."""
    cfg = nets.config
    with torch.no_grad():
        q_target = clamp_value_target(torch.minimum(*nets.critic_target(z_s, z_goal, action)), cfg)
    loss_pos, _ = losses.value_loss(nets.planning_value(z_s, z_goal), q_target, expectile=cfg.iql.expectile)
    v_neg = nets.planning_value(z_s, z_goal.roll(1, dims=0))
    loss_neg = (v_neg - cfg.planner.negative_value).clamp_min(0).pow(2).mean()
    return loss_pos + loss_neg, {
        "planning_value/loss": (loss_pos + loss_neg).item(),
        "planning_value/v_negative": v_neg.mean().item(),
    }


def iql_terms(
    nets: LatentNetworks,
    *,
    z_s: Tensor,
    z_goal: Tensor,
    z_next_target: Tensor,
    z_goal_target: Tensor,
    action: Tensor,
    reward: Tensor,
    done: Tensor,
    mask: Tensor | None = None,
    actor_input: tuple[Tensor, Tensor] | None = None,
    state: Tensor | None = None,
):
    """Goal-conditioned IQL on latents (steps 1-3 of the module doc). ``z_s, z_goal``: (B, Z) inputs of Q, V
    and pi (with gradients when the encoder trains); ``z_next_target, z_goal_target``: (B, Z) for the
    bootstrap, detached; ``action``: (B, A); ``reward, done, mask``: (B,); ``actor_input``: the (z_s, z_g)
    pi reads, when not the same as Q and V's (``iql.actor_reads_mean``); ``state``: (B, S) what pi also
    reads with ``policy.use_state`` (Q and V do not: the planner scores subgoals, which have no state).
    """
    cfg = nets.config
    iql = cfg.iql

    # 1. V <- expectile of the target Q at the dataset action.
    with torch.no_grad():
        q_target = clamp_value_target(
            torch.minimum(*nets.critic_target(z_s.detach(), z_goal.detach(), action)), cfg
        )
    v = nets.value(z_s, z_goal)
    loss_v, info = losses.value_loss(v, q_target, expectile=iql.expectile, mask=mask)

    # 2. pi <- AWR with A = Q_target - V (no gradient through the weights).
    advantage = q_target - v.detach()
    log_prob = nets.actor(*(actor_input or (z_s, z_goal)), state).log_prob(action).sum(-1)
    loss_pi, info_pi = losses.awr_actor_loss(
        log_prob, advantage, beta=iql.awr_beta, max_weight=iql.awr_max_weight, mask=mask
    )

    # 3. Q <- r + gamma (1 - done) V(s', g), the bootstrap from the (detached) value net.
    with torch.no_grad():
        v_next = nets.value(z_next_target, z_goal_target)
        td_target = clamp_value_target(reward + iql.discount * (1.0 - done) * v_next, cfg)
    q1, q2 = nets.critic(z_s, z_goal, action)
    loss_q, info_q = losses.critic_loss(q1, q2, td_target, mask=mask)

    info.update(info_pi | info_q)
    info["reward/reached"] = (reward == 0).float().mean().item()
    info.update(goal_use(nets, z_s=z_s.detach(), z_goal=z_goal.detach(), z_next=z_next_target, state=state))
    return {"value": loss_v, "actor": loss_pi, "critic": loss_q}, info


@torch.no_grad()
def goal_use(
    nets: LatentNetworks, *, z_s: Tensor, z_goal: Tensor, z_next: Tensor, state: Tensor | None = None
) -> dict[str, float]:
    """Does the actor use the goal, and does V rank goals? Logged every step (B, Z inputs, detached):

    ``actor/goal_sensitivity``: mean L2 change of pi's mean action when each sample's goal is swapped for
    another sample's (0: the actor ignores the goal; a state-only policy scores 0);
    ``value/next_minus_other``: mean V(s, s_{t+1}) - V(s, another sample's goal), positive when V ranks the
    reachable next frame above an unrelated goal (what the planner's value range relies on).
    """
    other = z_goal.roll(1, dims=0)
    mean, mean_other = nets.actor(z_s, z_goal, state).mean, nets.actor(z_s, other, state).mean
    v_next, v_other = nets.value(z_s, z_next), nets.value(z_s, other)
    return {
        "actor/goal_sensitivity": (mean - mean_other).norm(dim=-1).mean().item(),
        "value/next_minus_other": (v_next - v_other).mean().item(),
    }
