"""The lossy affordance model: a CVAE over future latents (paper Sec. 3.2, Eq. 3)."""

from __future__ import annotations

import torch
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

    def propose(self, z: Tensor, u: Tensor) -> Tensor:
        """The subgoal proposal for code ``u``: the mean of ``m(z' | z, u)`` (the planner's inner loop, so
        the last layer computes only the mean's half of its outputs)."""
        *hidden, last = self.decoder
        h = torch.cat([z, u], dim=-1)
        for layer in hidden:
            h = layer(h)
        mu = torch.nn.functional.linear(h, last.weight[: z.shape[-1]], last.bias[: z.shape[-1]])
        return z + mu if self.predict_delta else mu
