"""Hindsight relabeling: same episode, at or after t, the configured ratios, the documented reward."""

import numpy as np
import torch

from lerobot_flap.data.relabel import episode_end_per_frame, future_partner, sample_goals
from lerobot_flap.rewards import sparse_reward

FROM = np.array([0, 10, 13, 40])
TO = np.array([10, 13, 40, 41])


def _draw(n=200_000, fraction=0.1, seed=0):
    end = episode_end_per_frame(FROM, TO, 41)
    gen = torch.Generator().manual_seed(seed)
    valid = torch.nonzero(torch.arange(41) + 1 < end).squeeze(1)  # frames with a successor
    index = valid[torch.randint(len(valid), (n,), generator=gen)]
    goal, commanded = sample_goals(index, end, next_fraction=fraction, generator=gen)
    assert not commanded.any()  # offline: every goal is relabeled
    return index, goal, end


def test_episode_end_per_frame():
    end = episode_end_per_frame(FROM, TO, 41)
    assert end[0].item() == 10 and end[9].item() == 10 and end[10].item() == 13 and end[40].item() == 41


def test_goals_stay_in_the_episode_and_after_t():
    index, goal, end = _draw()
    assert (goal > index).all()
    assert (goal < end[index]).all()
    start = torch.as_tensor(FROM)[torch.searchsorted(torch.as_tensor(TO), index, right=True)]
    assert (goal >= start).all()


def test_next_state_ratio_matches_config():
    index, goal, end = _draw(fraction=0.3)
    n_future = end[index] - index - 1
    # P(goal = t+1) = f + (1 - f) / n_future for each sample
    expected = (0.3 + 0.7 / n_future.float()).mean().item()
    assert abs((goal == index + 1).float().mean().item() - expected) < 0.005


def test_future_goals_are_uniform_over_the_rest_of_the_episode():
    end = episode_end_per_frame(FROM, TO, 41)
    gen = torch.Generator().manual_seed(1)
    index = torch.full((270_000,), 13)  # episode [13, 40): 26 future frames
    goal, _ = sample_goals(index, end, next_fraction=0.0, generator=gen)
    counts = torch.bincount(goal - 14, minlength=26).float()
    assert counts.numel() == 26
    assert (counts / counts.mean() - 1).abs().max() < 0.05  # every offset 1..26, none favoured


def test_sparse_reward_rule():
    assert sparse_reward(torch.tensor([True, False])).tolist() == [0.0, -1.0]


def test_future_partner_masks_pairs_crossing_the_episode_end():
    end = episode_end_per_frame(FROM, TO, 41)
    partner, valid = future_partner(torch.tensor([0, 5, 13, 14]), end, dt=5)
    assert partner.tolist() == [5, 5, 18, 19]
    assert valid.tolist() == [1.0, 0.0, 1.0, 1.0]
