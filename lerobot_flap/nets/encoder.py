"""The lossy state encoder phi(z | s) with its variational information bottleneck (paper Sec. 3.1)."""

from __future__ import annotations

from torch import Tensor, nn

from ..configuration_flap import EncoderConfig
from .mlp import mlp


class VIBEncoder(nn.Module):
    """``(..., feature_dim)`` VQ-VAE features -> mean and log std of z, each ``(..., latent_dim)``."""

    def __init__(self, feature_dim: int, cfg: EncoderConfig):
        super().__init__()
        self.net = mlp(feature_dim, cfg.hidden_dims, 2 * cfg.latent_dim)
        self.min_log_std, self.max_log_std = cfg.min_log_std, cfg.max_log_std

    def forward(self, features: Tensor) -> tuple[Tensor, Tensor]:
        mu, log_std = self.net(features).chunk(2, dim=-1)
        return mu, log_std.clamp(self.min_log_std, self.max_log_std)
