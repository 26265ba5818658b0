"""The lossy affordance model: a CVAE over future latents (paper Sec. 3.2, Eq. 3)."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from ..configuration_flap import AffordanceConfig
from .mlp import mlp


class AffordanceCVAE(nn.Module):
    """Encoder ``q(u | z, z')`` and decoder ``m(z' | z, u)``, both diagonal Gaussians.

    Shapes: ``z, z'`` are ``(..., latent_dim)``; ``u`` is ``(..., u_dim)``.
    """

    def __init__(self, latent_dim: int, cfg: AffordanceConfig):
        super().__init__()
        self.u_dim = cfg.latent_dim
        self.predict_delta = cfg.predict_delta
        self.encoder = mlp(2 * latent_dim, cfg.hidden_dims, 2 * cfg.latent_dim)
        self.decoder = mlp(latent_dim + cfg.latent_dim, cfg.hidden_dims, 2 * latent_dim)

    def encode(self, z: Tensor, z_next: Tensor) -> tuple[Tensor, Tensor]:
        """``q(u | z, z')``: mean and log std of u."""
        mu, log_std = self.encoder(torch.cat([z, z_next], dim=-1)).chunk(2, dim=-1)
        return mu, log_std.clamp(-10.0, 2.0)

    def decode(self, z: Tensor, u: Tensor) -> tuple[Tensor, Tensor]:
        """``m(z' | z, u)``: mean and log std of z'."""
        mu, log_std = self.decoder(torch.cat([z, u], dim=-1)).chunk(2, dim=-1)
        if self.predict_delta:
            mu = z + mu
        return mu, log_std.clamp(-10.0, 2.0)

    def rollout(self, z0: Tensor, u: Tensor, project=None) -> Tensor:
        """Recursive subgoal proposals, the planner's inner loop: from ``z0`` (B, Z) with codes ``u``
        (B, N, K, U), z_k = the mean of ``m(z' | z_{k-1}, u_k)``, passed through ``project`` ((..., Z) ->
        (..., Z)) when given; returns (B, N, K, Z).

        Same result as K calls of :meth:`decode`, computed faster: the first layer split by input
        (W [z; u] = W_z z + W_u u) with the codes' share for all K steps in one matmul and z_0's once for
        all N samples, no concatenation, only the mean's half of the last layer, and the result stored
        step-major so that each step reads and writes contiguous rows (the returned tensor is a view)."""
        first, *hidden, last = self.decoder
        z_dim = z0.shape[-1]
        from_codes = F.linear(u, first.weight[:, z_dim:], first.bias)  # (B, N, K, H)
        w_z, w_mu, b_mu = first.weight[:, :z_dim], last.weight[:z_dim], last.bias[:z_dim]
        out = u.new_empty(u.shape[0], u.shape[2], u.shape[1], z_dim)  # (B, K, N, Z)
        z = z0[:, None]  # (B, 1, Z): broadcast over the samples at the first step
        for k in range(u.shape[2]):
            h = F.linear(z, w_z) + from_codes[:, :, k]
            for layer in hidden:
                h = layer(h)
            mu = F.linear(h, w_mu, b_mu)
            z = z + mu if self.predict_delta else mu
            z = out[:, k] = z if project is None else project(z)
        return out.transpose(1, 2)
