"""When a goal counts as reached, and the sparse reward that follows: every such rule of FLAP lives here.

* pre-training (``iql.reward_rule``): ``next_frame_reached``, the hindsight rule (the relabeled goal is
  s_{t+1}), or ``distance_reached`` on the VQ-VAE features (released code; threshold 3.0 there, here by
  default the median distance between consecutive frames' features, set from the data);
* fine-tuning: ``cosine_reached`` on the lossy latents, cos(mu_{s'}, z_g) >= eps (paper Sec. 3.3; released
  code's eps 0.95, ``lerobot-flap-finetune``'s 0.99, with episodes that run on past the env's success);
* planning (``planner.reach_metric``): ``subgoal_reached`` switches to the next subgoal by L2 or cosine, or
  never (timeout-only switching, the released code's).

A reached goal gives reward 0 and ends the bootstrap; any other step gives -1 (``sparse_reward``).
"""

import torch
from torch import Tensor


def next_frame_reached(goal_index: Tensor, next_index: Tensor) -> Tensor:
    """(B,) bool: the relabeled goal frame is the transition's next frame (indices (B,))."""
    return goal_index == next_index


def distance_reached(x: Tensor, goal: Tensor, threshold: float) -> Tensor:
    """(B,) bool: ||x - goal||_2 < threshold, for (B, D) features or latents."""
    return (x - goal).norm(dim=-1) < threshold


def cosine(x: Tensor, goal: Tensor) -> Tensor:
    """(B,) cos(x, goal), for (B, D) latents."""
    return torch.nn.functional.cosine_similarity(x, goal, dim=-1)


def cosine_reached(x: Tensor, goal: Tensor, threshold: float) -> Tensor:
    """(B,) bool: cos(x, goal) >= threshold, for (B, D) latents."""
    return cosine(x, goal) >= threshold


def subgoal_reached(z: Tensor, subgoal: Tensor, metric: str, threshold: float) -> Tensor:
    """(B,) bool: has mu_z ``z`` (B, Z) reached ``subgoal`` (B, Z) under ``metric`` (``l2``, ``cosine``, or
    ``none``: never, so subgoals switch on timeout only)?"""
    if metric == "none":
        return torch.zeros(z.shape[0], dtype=torch.bool, device=z.device)
    if metric == "cosine":
        return cosine_reached(z, subgoal, threshold)
    return distance_reached(z, subgoal, threshold)


def sparse_reward(reached: Tensor) -> Tensor:
    """The paper's sparse reward: 0 when the goal is reached, else -1."""
    return reached.float() - 1.0
