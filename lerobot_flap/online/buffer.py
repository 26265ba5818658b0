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


class TrajectoryBuffer:
    """Append-only storage of online trajectories: preallocated, grown by doubling (appending is amortized
    O(trajectory)), at most ``capacity`` frames, the oldest trajectories dropped first."""

    def __init__(
        self, grid: int, action_dim: int, latent_dim: int, capacity: int = 1_000_000, state_dim: int = 0
    ):
        self.capacity = capacity
        self._size = 0
        self._codes = torch.zeros((0, grid, grid), dtype=torch.int16)
        self._states = torch.zeros((0, state_dim))  # each frame's standardized state (policy.use_state)
        self._actions = torch.zeros((0, action_dim))
        self._goals = torch.zeros((0, latent_dim))
        self._episode_end = torch.zeros(0, dtype=torch.long)
        self._valid: Tensor | None = None  # frames with a successor, derived lazily after each change

    # views of the filled part
    codes = property(lambda self: self._codes[: self._size])
    states = property(lambda self: self._states[: self._size])
    actions = property(lambda self: self._actions[: self._size])
    goals = property(lambda self: self._goals[: self._size])
    episode_end = property(lambda self: self._episode_end[: self._size])

    def __len__(self) -> int:
        return self._size

    @property
    def valid_index(self) -> Tensor:
        """(n,) the frames t that have a successor in their trajectory (what can be sampled as s_t)."""
        if self._valid is None:
            self._valid = torch.nonzero(torch.arange(len(self)) + 1 < self.episode_end).squeeze(1)
        return self._valid

    @property
    def num_transitions(self) -> int:
        return len(self.valid_index)

    def _reserve(self, n: int) -> None:
        if n <= len(self._codes):
            return
        new = max(n, 2 * len(self._codes), 1024)

        def grow(t: Tensor) -> Tensor:
            out = torch.zeros((new, *t.shape[1:]), dtype=t.dtype)
            out[: self._size] = t[: self._size]
            return out

        self._codes, self._actions, self._states = grow(self._codes), grow(self._actions), grow(self._states)
        self._goals, self._episode_end = grow(self._goals), grow(self._episode_end)

    def add(self, codes: Tensor, actions: Tensor, goals: Tensor, states: Tensor | None = None) -> None:
        """One trajectory: codes (T + 1, h, w) and states (T + 1, S; when the buffer has ``state_dim``) of its
        frames, actions (T, A) and commanded goals (T, Z); the final frame's action and goal are zero padding
        (it is never sampled as s_t)."""
        if len(codes) != len(actions) + 1 or len(actions) != len(goals) or len(actions) < 1:
            raise ValueError("a trajectory needs T + 1 frames for T >= 1 actions and goals")
        if (states is None) != (self._states.shape[1] == 0) or (
            states is not None and len(states) != len(codes)
        ):
            raise ValueError(
                f"this buffer stores {self._states.shape[1]}-d states: pass one per frame iff it is > 0"
            )
        n, start = len(codes), self._size
        while self._size and self._size + n > self.capacity:
            self._drop_oldest()
            start = self._size
        self._reserve(start + n)
        end = start + n
        self._codes[start:end] = codes.to(torch.int16).cpu()
        if states is not None:
            self._states[start:end] = states.float().cpu()
        self._actions[start : end - 1] = actions.float().cpu()
        self._actions[end - 1] = 0
        self._goals[start : end - 1] = goals.float().cpu()
        self._goals[end - 1] = 0
        self._episode_end[start:end] = end
        self._size = end
        self._valid = None

    def _drop_oldest(self) -> None:
        n = int(self._episode_end[0])
        keep = slice(n, self._size)
        for name in ("_codes", "_states", "_actions", "_goals"):
            t = getattr(self, name)
            t[: self._size - n] = t[keep].clone()
        self._episode_end[: self._size - n] = self._episode_end[keep] - n
        self._size -= n
        self._valid = None

    def sample_transitions(self, n: int, generator: torch.Generator) -> Tensor:
        """(n,) frame indices t, uniform over the frames with a successor in their trajectory."""
        valid = self.valid_index
        return valid[torch.randint(len(valid), (n,), generator=generator)]

    def state_dict(self) -> dict:
        return {
            "codes": self.codes.clone(),
            "actions": self.actions.clone(),
            "goals": self.goals.clone(),
            "episode_end": self.episode_end.clone(),
            "states": self.states.clone(),
        }

    def load_state_dict(self, state: dict) -> None:
        self._size = 0
        self._reserve(len(state["codes"]))
        n = len(state["codes"])
        self._codes[:n], self._actions[:n] = state["codes"], state["actions"]
        self._goals[:n], self._episode_end[:n] = state["goals"], state["episode_end"]
        if "states" in state:
            self._states[:n] = state["states"]
        self._size = n
        self._valid = None
