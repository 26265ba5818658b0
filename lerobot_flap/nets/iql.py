"""Goal-conditioned IQL heads on ``[z_s, z_g]``: twin Q, V and a Gaussian policy with state-independent
std."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from ..configuration_flap import IQLConfig
from .mlp import mlp


class TwinQ(nn.Module):
    """``Q_1, Q_2(z_s, z_g, a)``: two independent MLPs; ``forward`` returns both, each ``(B,)``."""

    def __init__(self, latent_dim: int, action_dim: int, cfg: IQLConfig):
        super().__init__()
        self.q1 = mlp(2 * latent_dim + action_dim, cfg.hidden_dims, 1)
        self.q2 = mlp(2 * latent_dim + action_dim, cfg.hidden_dims, 1)

    def forward(self, z: Tensor, z_goal: Tensor, action: Tensor) -> tuple[Tensor, Tensor]:
        x = torch.cat([z, z_goal, action], dim=-1)
        return self.q1(x).squeeze(-1), self.q2(x).squeeze(-1)


class ValueNet(nn.Module):
    """``V(z_s, z_g)`` -> ``(...)``."""

    def __init__(self, latent_dim: int, cfg: IQLConfig):
        super().__init__()
        self.net = mlp(2 * latent_dim, cfg.hidden_dims, 1)

    def forward(self, z: Tensor, z_goal: Tensor) -> Tensor:
        return self.net(torch.cat([z, z_goal], dim=-1)).squeeze(-1)

    def chain(self, z0: Tensor, subgoals: Tensor) -> Tensor:
        """``V(z_{k-1}, z_k)`` along plans: ``z0`` (B, Z), ``subgoals`` (B, N, K, Z) -> (B, N, K), with z_0 =
        z0.

        Same result as :meth:`forward` on the pairs, computed faster: the first layer split by input
        (W [a; b] = W_a a + W_b b), so each subgoal is projected once as a target and once as a source and
        no pairs are concatenated; step-major internally (contiguous for what ``AffordanceCVAE.rollout``
        returns)."""
        first, *rest = self.net
        z_dim = z0.shape[-1]
        w_from, w_to = first.weight[:, :z_dim], first.weight[:, z_dim:]
        steps = subgoals.transpose(1, 2)  # (B, K, N, Z)
        h = F.linear(steps, w_to, first.bias)  # each subgoal as its pair's target
        h[:, 1:] += F.linear(steps[:, :-1], w_from)  # ... and as the next pair's source
        h[:, 0] += F.linear(z0, w_from)[:, None]
        for layer in rest:
            h = layer(h)
        return h.squeeze(-1).transpose(1, 2)


class GaussianActor(nn.Module):
    """``pi(a | z_s, z_g[, x_s]) = N(tanh(mu(.)), diag(exp(log_std)))`` with a learned, state-independent std;
    ``x_s`` is the standardized proprioceptive state when ``state_dim > 0`` (``policy.use_state``).

    Actions live in LeRobot's normalized space ([-1, 1] under MIN_MAX), hence the tanh on the mean.
    """

    def __init__(self, latent_dim: int, action_dim: int, cfg: IQLConfig, state_dim: int = 0):
        super().__init__()
        self.state_dim = state_dim
        self.net = mlp(2 * latent_dim + state_dim, cfg.hidden_dims, action_dim)
        self.log_std = nn.Parameter(torch.full((action_dim,), cfg.policy_init_log_std))
        self.min_log_std, self.max_log_std = cfg.policy_min_log_std, cfg.policy_max_log_std

    def forward(self, z: Tensor, z_goal: Tensor, state: Tensor | None = None) -> torch.distributions.Normal:
        if (state is None) != (self.state_dim == 0):
            raise ValueError(
                f"this actor reads a {self.state_dim}-d state (policy.use_state): pass it iff "
                f"state_dim > 0, got {None if state is None else tuple(state.shape)}."
            )
        inputs = [z, z_goal] if state is None else [z, z_goal, state.to(z.dtype)]
        mean = torch.tanh(self.net(torch.cat(inputs, dim=-1)))
        std = self.log_std.clamp(self.min_log_std, self.max_log_std).exp().expand_as(mean)
        return torch.distributions.Normal(mean, std)
