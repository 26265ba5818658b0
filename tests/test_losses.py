"""Each loss against values computed by hand on small tensors."""

import math

import pytest
import torch

from lerobot_flap import losses


def test_expectile_value_loss_weights_positive_errors_by_tau():
    v = torch.tensor([0.0, 0.0])
    q = torch.tensor([1.0, -1.0])  # under-estimate weighted 0.8, over-estimate 0.2
    loss, info = losses.value_loss(v, q, expectile=0.8)
    assert loss.item() == pytest.approx((0.8 * 1 + 0.2 * 1) / 2)
    assert info["value/v_mean"] == 0.0


def test_expectile_loss_respects_mask():
    v = torch.tensor([0.0, 0.0])
    q = torch.tensor([1.0, -1.0])
    loss, _ = losses.value_loss(v, q, expectile=0.8, mask=torch.tensor([0.0, 1.0]))
    assert loss.item() == pytest.approx(0.2)


def test_awr_weights_are_exponentiated_and_clipped():
    log_prob = torch.tensor([-1.0, -2.0, -3.0])
    adv = torch.tensor([0.0, 1.0, -1.0])
    loss, info = losses.awr_actor_loss(log_prob, adv, beta=0.5, max_weight=3.0)
    weights = [1.0, 3.0, math.exp(-2.0)]  # exp(adv / beta) = 1, e^2 -> clipped to 3, e^-2
    expected = -(weights[0] * -1 + weights[1] * -2 + weights[2] * -3) / 3
    assert loss.item() == pytest.approx(expected, rel=1e-6)
    assert info["actor/adv_weight"] == pytest.approx(sum(weights) / 3, rel=1e-6)
    assert info["actor/weight_clipped"] == pytest.approx(1 / 3)
    ess = sum(weights) ** 2 / (3 * sum(w * w for w in weights))  # Kish's effective sample size, as a fraction
    assert info["actor/weight_ess"] == pytest.approx(ess, rel=1e-6)


def test_awr_effective_sample_size_is_one_for_behaviour_cloning_and_falls_as_weights_saturate():
    log_prob, adv = torch.zeros(1000), torch.linspace(-1, 1, 1000)
    bc = losses.awr_actor_loss(log_prob, adv, beta=1e6, max_weight=100.0)[1]
    assert bc["actor/weight_ess"] == pytest.approx(1.0) and bc["actor/weight_clipped"] == 0.0
    sharp = losses.awr_actor_loss(log_prob, adv, beta=0.01, max_weight=100.0)[1]
    assert sharp["actor/weight_ess"] < 0.6 and sharp["actor/weight_clipped"] > 0.4


def test_critic_loss_sums_both_heads():
    loss, info = losses.critic_loss(torch.tensor([0.0]), torch.tensor([1.0]), torch.tensor([1.0]))
    assert loss.item() == pytest.approx(1.0)
    assert info["critic/q_min"] == 0.0


def test_vib_kl_to_standard_normal():
    mu = torch.tensor([[1.0, 0.0]])
    log_std = torch.tensor([[0.0, math.log(2.0)]])
    # dim 1: 0.5 * mu^2 = 0.5; dim 2: 0.5 * (sigma^2 - 1 - 2 log sigma) = 0.5 * (3 - 2 ln 2)
    kl = 0.5 + 0.5 * (3 - 2 * math.log(2.0))
    loss, info = losses.vib_loss(mu, log_std, alpha=0.1)
    assert info["encoder/kl"] == pytest.approx(kl, rel=1e-6)
    assert loss.item() == pytest.approx(0.1 * kl, rel=1e-6)


def test_gaussian_kl_closed_form():
    # KL(N(0, 1) || N(1, 2^2)) = ln 2 + (1 + 1) / 8 - 1/2
    kl = losses.gaussian_kl(torch.zeros(1), torch.zeros(1), torch.ones(1), torch.full((1,), math.log(2.0)))
    assert kl.item() == pytest.approx(math.log(2.0) + 2 / 8 - 0.5, rel=1e-6)


def test_cvae_elbo():
    zeros = torch.zeros(1, 2)
    # m(z'|z,u) = N(0, 1), phi(z'|s') = N(1, 1) in 2 dims: KL = 2 * 0.5; q(u) = N(1, 1) in 2 dims: KL = 1
    loss, info = losses.affordance_loss(
        zeros, zeros, torch.ones(1, 2), zeros, torch.ones(1, 2), zeros, beta=0.1
    )
    assert info["affordance/recon"] == pytest.approx(1.0)
    assert info["affordance/kl"] == pytest.approx(1.0)
    assert loss.item() == pytest.approx(1.0 + 0.1 * 1.0)


def test_cvae_smooth_l1_reconstruction_and_code_spread():
    # the released code's error: smooth-L1 of the means, |3| - 0.5 in each of 2 dims, whatever the stds
    zeros = torch.zeros(2, 2)
    u_mu = torch.tensor([[1.0, 1.0], [-1.0, -1.0]])  # KL 1 each; spread over the batch sqrt(2) per dim
    loss, info = losses.affordance_loss(
        zeros,
        torch.full((2, 2), 3.0),
        torch.full((2, 2), 3.0),
        zeros,
        u_mu,
        zeros,
        beta=0.1,
        recon="smooth_l1",
    )
    assert info["affordance/recon"] == pytest.approx(5.0)
    assert info["affordance/u_std"] == pytest.approx(math.sqrt(2.0))
    assert loss.item() == pytest.approx(5.0 + 0.1 * 1.0)


def test_polyak_update_moves_target_by_rate():
    source, target = torch.nn.Linear(1, 1), torch.nn.Linear(1, 1)
    with torch.no_grad():
        source.weight.fill_(1.0)
        target.weight.fill_(0.0)
    losses.polyak_update(target, source, 0.05)
    assert target.weight.item() == pytest.approx(0.05)
