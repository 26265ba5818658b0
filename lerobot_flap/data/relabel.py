"""Hindsight goal relabeling over episode boundaries, as pure functions with an explicit generator.

Frames are addressed by their absolute dataset ``index``; ``episode_end`` gives, for every frame, the
exclusive end index of its episode (``dataset_to_index`` of LeRobot's episode table). A transition is
``(t, t + 1)`` with ``t + 1 < episode_end[t]``.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor


def episode_end_per_frame(episode_from: np.ndarray, episode_to: np.ndarray, num_frames: int) -> Tensor:
    """``(num_frames,)`` exclusive episode end of every frame, from LeRobot's per-episode index ranges."""
    end = torch.full((num_frames,), -1, dtype=torch.long)
    for start, stop in zip(episode_from.tolist(), episode_to.tolist(), strict=True):
        end[start:stop] = stop
    return end


def sample_goals(
    index: Tensor, episode_end: Tensor, *, next_state_fraction: float, generator: torch.Generator
) -> Tensor:
    """Relabeled goal index for each frame ``t`` in ``index`` (B,): with probability
    ``next_state_fraction`` the next frame ``t + 1``, otherwise uniform over ``t + 1 .. T - 1`` of the same
    episode (``T = episode_end[t]``), drawn fresh for every sample. Requires ``t + 1 < T``.
    """
    end = episode_end[index]
    n_future = (end - index - 1).clamp_min(1)  # frames strictly after t
    offset = 1 + (torch.rand(index.shape, generator=generator) * n_future).long().clamp_max(n_future - 1)
    use_next = torch.rand(index.shape, generator=generator) < next_state_fraction
    return torch.where(use_next, index + 1, index + offset)


def sparse_reward(reached: Tensor) -> Tensor:
    """The paper's sparse reward: 0 when the goal is reached, else -1."""
    return reached.float() - 1.0


def future_partner(index: Tensor, episode_end: Tensor, dt: int) -> tuple[Tensor, Tensor]:
    """The frame ``t + dt`` paired with each ``t`` for the affordance model, and a (B,) 0/1 mask of the pairs
    that stay inside their episode (the others point at ``t`` and must be ignored).
    """
    partner = index + dt
    valid = partner < episode_end[index]
    return torch.where(valid, partner, index), valid.float()
