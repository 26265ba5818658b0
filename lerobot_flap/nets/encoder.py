"""The lossy state encoder phi(z | s) with its variational information bottleneck (paper Sec. 3.1)."""

from __future__ import annotations

import torch
from torch import Tensor, nn

from ..configuration_flap import EncoderConfig
from .mlp import mlp


class VIBEncoder(nn.Module):
    """``(..., feature_dim)`` VQ-VAE features -> mean and log std of z, each ``(..., latent_dim)``.

    The features are first standardized per dimension with statistics of the offline data, fixed once the
    backbone is frozen (:meth:`set_input_statistics`): raw VQ-VAE features vary little across frames
    (the background dominates), and unscaled they slow the RL losses' shaping of z by an order of magnitude.
    Each feature's std is floored at ``input_std_floor`` times the mean std over features, so a grid cell
    that was (nearly) constant in the fitted frames is never amplified more than 1/floor times the typical
    feature where it differs later (another look, another scene: where FLAP must generalize).
    """

    def __init__(self, feature_dim: int, cfg: EncoderConfig):
        super().__init__()
        self.net = mlp(feature_dim, cfg.hidden_dims, 2 * cfg.latent_dim)
        with torch.no_grad():
            self.net[-1].bias[cfg.latent_dim :].fill_(cfg.init_log_std)  # the log-std head's half
        self.min_log_std, self.max_log_std = cfg.min_log_std, cfg.max_log_std
        self.input_std_floor = cfg.input_std_floor
        self.register_buffer("input_mean", torch.zeros(feature_dim))
        self.register_buffer("input_std", torch.ones(feature_dim))

    @torch.no_grad()
    def set_input_statistics(self, features: Tensor) -> None:
        """Fix the standardization from ``(N, feature_dim)`` features of the offline data."""
        std = features.std(0)
        self.input_mean.copy_(features.mean(0))
        self.input_std.copy_(std.clamp_min(max(self.input_std_floor * std.mean().item(), 1e-6)))

    def forward(self, features: Tensor) -> tuple[Tensor, Tensor]:
        mu, log_std = self.net((features - self.input_mean) / self.input_std).chunk(2, dim=-1)
        return mu, log_std.clamp(self.min_log_std, self.max_log_std)
