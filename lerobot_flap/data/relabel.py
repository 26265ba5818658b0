"""Hindsight goal relabeling over episode boundaries, as pure functions with an explicit generator.

Frames are addressed by their index in a frame table (the dataset's offline, the replay buffer's online);
``episode_end`` gives, for every frame, the exclusive end index of its episode (offline:
``dataset_to_index`` of LeRobot's episode table). A transition is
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


def sample_goals(index: Tensor, episode_end: Tensor, *, next_fraction: float, future_fraction: float | None = None,
                 generator: torch.Generator) -> tuple[Tensor, Tensor]:
    """The one goal sampler of offline and online data: for each frame ``t`` in ``index`` (B,), a relabeled
    goal index and a (B,) bool mask of the samples left to another goal (the commanded subgoal online).

    With probability ``next_fraction`` the goal is the next frame ``t + 1``; with ``future_fraction`` it is
    uniform over ``t + 1 .. T - 1`` of the same episode (``T = episode_end[t]``, exclusive), drawn fresh for
    every sample; with the rest (none when ``future_fraction`` is None, i.e. ``1 - next_fraction``) the mask is
    set (the returned index is then a future frame, to be replaced). Requires ``t + 1 < T``.
    """
    if future_fraction is None:
        future_fraction = 1.0 - next_fraction
    u = torch.rand(index.shape, generator=generator)
    n_future = (episode_end[index] - index - 1).clamp_min(1)  # frames strictly after t
    future = index + 1 + (torch.rand(index.shape, generator=generator) * n_future).long().clamp_max(n_future - 1)
    return torch.where(u < next_fraction, index + 1, future), u >= next_fraction + future_fraction


def future_partner(index: Tensor, episode_end: Tensor, dt: int) -> tuple[Tensor, Tensor]:
    """The frame ``t + dt`` paired with each ``t`` for the affordance model, and a (B,) 0/1 mask of the pairs
    that stay inside their episode (the others point at ``t`` and must be ignored).
    """
    partner = index + dt
    valid = partner < episode_end[index]
    return torch.where(valid, partner, index), valid.float()
