"""The online replay buffer: whole trajectories in the frozen backbone's code space.

The encoder is frozen during fine-tuning, so each online frame is encoded once when it is collected and
the buffer holds its VQ-VAE codes (as the pre-training cache does), plus the normalized action and the
latent goal the policy was pursuing (the commanded subgoal). Frames are addressed like the offline cache:
``episode_end[i]`` is the exclusive end of frame i's trajectory; a trajectory of T steps holds T + 1 frames,
the last one (its final observation) only ever a next state or a goal.
"""

from __future__ import annotations

import torch
from torch import Tensor


def sample_online_goals(index: Tensor, episode_end: Tensor, *, next_fraction: float, future_fraction: float,
                        generator: torch.Generator) -> tuple[Tensor, Tensor]:
    """For each transition ``t`` (B,): a goal frame index and a (B,) bool mask of the samples whose goal is
    instead the commanded one stored at ``t``. With probability ``next_fraction`` the goal is s_{t+1}, with
    ``future_fraction`` uniform over s_{t+1} .. s_{T} of the same trajectory, else the commanded goal."""
    u = torch.rand(index.shape, generator=generator)
    n_future = (episode_end[index] - index - 1).clamp_min(1)
    future = index + 1 + (torch.rand(index.shape, generator=generator) * n_future).long().clamp_max(n_future - 1)
    goal = torch.where(u < next_fraction, index + 1, future)
    return goal, u >= next_fraction + future_fraction


class TrajectoryBuffer:
    """Append-only storage of online trajectories (grows as needed; ``capacity`` frames at most, oldest
    trajectories dropped first)."""

    def __init__(self, grid: int, action_dim: int, latent_dim: int, capacity: int = 1_000_000):
        self.capacity = capacity
        self.codes = torch.zeros((0, grid, grid), dtype=torch.int16)
        self.actions = torch.zeros((0, action_dim))
        self.goals = torch.zeros((0, latent_dim))
        self.episode_end = torch.zeros(0, dtype=torch.long)

    def __len__(self) -> int:
        return len(self.codes)

    @property
    def num_transitions(self) -> int:
        return int((torch.arange(len(self)) + 1 < self.episode_end).sum())

    def add(self, codes: Tensor, actions: Tensor, goals: Tensor) -> None:
        """One trajectory: codes (T + 1, h, w) of its frames, actions (T, A) and commanded goals (T, Z)."""
        if len(codes) != len(actions) + 1 or len(actions) != len(goals) or len(actions) < 1:
            raise ValueError("a trajectory needs T + 1 frames for T >= 1 actions and goals")
        start = len(self)
        pad = lambda x: torch.cat([x.float(), torch.zeros(1, x.shape[1])])  # noqa: E731 (the final frame)
        self.codes = torch.cat([self.codes, codes.to(torch.int16).cpu()])
        self.actions = torch.cat([self.actions, pad(actions.cpu())])
        self.goals = torch.cat([self.goals, pad(goals.cpu())])
        self.episode_end = torch.cat([self.episode_end, torch.full((len(codes),), start + len(codes))])
        while len(self) > self.capacity:
            self._drop_oldest()

    def _drop_oldest(self) -> None:
        n = int(self.episode_end[0])
        self.codes, self.actions, self.goals = self.codes[n:], self.actions[n:], self.goals[n:]
        self.episode_end = self.episode_end[n:] - n

    def sample_transitions(self, n: int, generator: torch.Generator) -> Tensor:
        """(n,) frame indices t, uniform over the frames with a successor in their trajectory."""
        valid = torch.nonzero(torch.arange(len(self)) + 1 < self.episode_end).squeeze(1)
        return valid[torch.randint(len(valid), (n,), generator=generator)]

    def state_dict(self) -> dict:
        return {"codes": self.codes, "actions": self.actions, "goals": self.goals, "episode_end": self.episode_end}

    def load_state_dict(self, state: dict) -> None:
        self.codes, self.actions = state["codes"], state["actions"]
        self.goals, self.episode_end = state["goals"], state["episode_end"]
