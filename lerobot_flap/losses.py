"""FLAP's losses as pure functions of tensors. Each returns ``(loss, info)``; ``info`` holds floats with
namespaced keys for LeRobot's logger. ``mask`` arguments are ``(B,)`` 0/1 weights (invalid samples 0).

Shapes: ``B`` batch, ``Z`` latent dim of z, ``U`` latent dim of the affordance code u, ``A`` action dim.
"""

from __future__ import annotations

import torch
from torch import Tensor


def masked_mean(x: Tensor, mask: Tensor | None) -> Tensor:
    """Mean of ``x`` (B,) over the samples where ``mask`` (B,) is 1; plain mean when ``mask`` is None."""
    if mask is None:
        return x.mean()
    return (x * mask).sum() / mask.sum().clamp_min(1.0)


def gaussian_kl(mu_p: Tensor, log_std_p: Tensor, mu_q: Tensor, log_std_q: Tensor) -> Tensor:
    """KL(N(mu_p, sigma_p) || N(mu_q, sigma_q)) of diagonal Gaussians, summed over the last dim: ``(..., D) ->
    (...)``."""
    var_p, var_q = (2 * log_std_p).exp(), (2 * log_std_q).exp()
    kl = log_std_q - log_std_p + (var_p + (mu_p - mu_q).pow(2)) / (2 * var_q) - 0.5
    return kl.sum(-1)


def standard_normal_kl(mu: Tensor, log_std: Tensor) -> Tensor:
    """KL(N(mu, sigma) || N(0, I)), summed over the last dim: ``(..., D) -> (...)``."""
    return gaussian_kl(mu, log_std, torch.zeros_like(mu), torch.zeros_like(log_std))


def expectile_weight(diff: Tensor, expectile: float) -> Tensor:
    """IQL's asymmetric weight |tau - 1(diff < 0)| for ``diff = target - prediction``."""
    return torch.where(diff < 0, 1.0 - expectile, expectile)


def value_loss(
    v: Tensor, q_target: Tensor, *, expectile: float, mask: Tensor | None = None
) -> tuple[Tensor, dict[str, float]]:
    """IQL's V loss (IQL Eq. 5): E[ |tau - 1(Q - V < 0)| (Q_target(s,a,g) - V(s,g))^2 ].

    ``v``: (B,) V(z_s, z_g); ``q_target``: (B,) min of the twin target Qs, already detached.
    """
    diff = q_target - v
    loss = masked_mean(expectile_weight(diff, expectile) * diff.pow(2), mask)
    return loss, {
        "value/loss": loss.item(),
        "value/v_min": v.min().item(),
        "value/v_mean": v.mean().item(),
        "value/v_max": v.max().item(),
    }


def critic_loss(
    q1: Tensor, q2: Tensor, td_target: Tensor, *, mask: Tensor | None = None
) -> tuple[Tensor, dict[str, float]]:
    """IQL's Q loss (IQL Eq. 6): E[(r + gamma (1 - done) V(s', g) - Q_i(s, a, g))^2] for both Qs.

    ``q1, q2``: (B,); ``td_target``: (B,), detached.
    """
    loss = masked_mean((q1 - td_target).pow(2) + (q2 - td_target).pow(2), mask)
    q = torch.minimum(q1, q2)
    return loss, {
        "critic/loss": loss.item(),
        "critic/q_min": q.min().item(),
        "critic/q_mean": q.mean().item(),
        "critic/q_max": q.max().item(),
        "critic/target_mean": td_target.mean().item(),
    }


def awr_actor_loss(
    log_prob: Tensor, advantage: Tensor, *, beta: float, max_weight: float, mask: Tensor | None = None
) -> tuple[Tensor, dict[str, float]]:
    """Advantage-weighted regression (IQL Eq. 7): -E[min(exp(A / beta), max_weight) log pi(a | s, g)].

    ``log_prob``: (B,) log pi of the dataset action; ``advantage``: (B,) Q_target - V, detached.
    """
    weight = torch.exp(advantage / beta).clamp(max=max_weight)
    loss = masked_mean(-weight * log_prob, mask)
    with torch.no_grad():  # how many samples the actor learns from: 1 when all weigh alike (BC)
        ess = weight.sum().pow(2) / (weight.numel() * weight.pow(2).sum()).clamp(min=1e-12)
    return loss, {
        "actor/loss": loss.item(),
        "actor/adv_mean": advantage.mean().item(),
        "actor/adv_weight": weight.mean().item(),
        "actor/weight_clipped": (weight >= max_weight).float().mean().item(),
        "actor/weight_ess": ess.item(),
        "actor/log_prob": log_prob.mean().item(),
    }


def vib_loss(mu: Tensor, log_std: Tensor, *, alpha: float) -> tuple[Tensor, dict[str, float]]:
    """The information bottleneck of paper Eq. 2: alpha * E[KL(phi(z | s) || N(0, I))].

    ``mu, log_std``: (..., Z) of the encoded states and goals; the KL is averaged over the leading dims.
    """
    kl = standard_normal_kl(mu, log_std).mean()
    with torch.no_grad():  # per latent dimension: how many carry information (KL above 0.1 nat)
        kl_per_dim = (standard_normal_kl(mu[..., None], log_std[..., None])).flatten(0, -2).mean(0)
    return alpha * kl, {
        "encoder/kl": kl.item(),
        "encoder/vib_alpha": alpha,
        "encoder/std_mean": log_std.exp().mean().item(),
        "encoder/active_dims": (kl_per_dim > 0.1).sum().item(),
    }


def affordance_loss(
    pred_mu: Tensor,
    pred_log_std: Tensor,
    target_mu: Tensor,
    target_log_std: Tensor,
    u_mu: Tensor,
    u_log_std: Tensor,
    *,
    beta: float,
    recon: str = "kl",
    mask: Tensor | None = None,
) -> tuple[Tensor, dict[str, float]]:
    """Negative ELBO of the lossy affordance CVAE (paper Eq. 3):
    E[KL(m(z' | z, u) || phi(z' | s'))] + beta * E[KL(q(u | z, z') || N(0, I))].

    ``pred_*``: (B, Z) the decoder's Gaussian; ``target_*``: (B, Z) phi(z' | s'), detached;
    ``u_*``: (B, U) the CVAE encoder's Gaussian. ``recon="smooth_l1"`` replaces the first KL by the
    smooth-L1 error of the means, summed over Z (the released code's). ``affordance/u_std``: the spread of
    the code means over the batch, averaged over U (1 when q(u) matches the N(0, I) prior of the planner).
    """
    if recon == "kl":
        error = gaussian_kl(pred_mu, pred_log_std, target_mu, target_log_std)
    else:
        error = torch.nn.functional.smooth_l1_loss(pred_mu, target_mu, reduction="none").sum(-1)
    recon_loss = masked_mean(error, mask)
    kl = masked_mean(standard_normal_kl(u_mu, u_log_std), mask)
    codes = u_mu.detach() if mask is None else u_mu.detach()[mask.bool()]
    u_std = codes.std(0).mean().item() if len(codes) > 1 else float("nan")
    return recon_loss + beta * kl, {
        "affordance/recon": recon_loss.item(),
        "affordance/kl": kl.item(),
        "affordance/u_std": u_std,
    }


@torch.no_grad()
def polyak_update(target: torch.nn.Module, source: torch.nn.Module, rate: float) -> None:
    """target <- (1 - rate) * target + rate * source, for every parameter (one fused call)."""
    torch._foreach_lerp_(list(target.parameters()), list(source.parameters()), rate)
