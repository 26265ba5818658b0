"""Subgoal planning in the lossy latent space (paper Sec. 3.2, Eq. 5; appendix B "Planning").

Two layers, each testable alone:

* :func:`mppi` is a model-free optimizer: it minimizes any batched cost over sequences of latent codes
  u_{1:K}, starting from prior samples and refining around the importance-weighted mean.
* :class:`SubgoalPlanner` turns the affordance model and the value function into that cost: it rolls the
  affordance model out from z_0 with the codes, and scores the subgoals with Eq. 5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import partial

import torch
from torch import Tensor

from .errors import check


@dataclass
class PlannerConfig:
    """MPPI over the affordance codes u_1..K (defaults: the paper's appendix B; the released code where the
    paper is silent)."""

    num_samples: int = 1024  # candidate code sequences per round (paper: 1024)
    # K; the last planned subgoal is replaced by the final goal when executed (paper: 4)
    num_subgoals: int = 4
    # std of the Gaussian perturbation of each refinement round (paper: 1.0, 0.5, 0.2, 0.1, 0.1)
    noise_scales: list[float] = field(default_factory=lambda: [1.0, 0.5, 0.2, 0.1, 0.1])
    # (eta_1, eta_2, eta_3) of Eq. 5: below-V_min, above-V_max and code-prior weights (paper: 1, 1, 0.1)
    eta: list[float] = field(default_factory=lambda: [1.0, 1.0, 0.1])
    v_min: float = -30.0  # the low end of the value range of a transition between subgoals (released: -30)
    v_max: float = -15.0  # the high end of the value range of a transition between subgoals (released: -15)
    temperature: float = 0.1  # MPPI weights exp(-cost / temperature) (released code: 0.1); 0 keeps the best
    # the cost minimized: "paper" (default), Eq. 5: ||z_g - z_K|| + the value-range penalties on every
    # transition V(z_{k-1}, z_k) + eta_3 (-log p(u)); "released", the released code's (its cost_mode l2_vf):
    # ||z_g - z_K|| - V(z_K, z_g) (the value of reaching the goal from the last subgoal) + the range penalties
    # on the first and the last transition only + eta_3 ||u||^2
    cost: str = "paper"
    # when the policy moves on to the next subgoal before its timeout: "none" (default, the released code):
    # never, subgoals switch by timeout only; "l2": when the L2 distance of mu_z to the subgoal is below
    # reach_threshold; "cosine": when their cosine similarity is at least it (released code's online reward:
    # 0.95)
    reach_metric: str = "none"
    # the threshold of reach_metric. An L2 threshold must be calibrated to the latent scale: on trained
    # encoders here consecutive frames' mu_z lie about 0.4-1.1 apart, so 1.0 counts a subgoal as reached
    # almost at once.
    reach_threshold: float = 1.0
    # steps before switching to the next subgoal anyway; None means h = affordance.dt (paper)
    timeout: int | None = None
    # hand over to the final goal once the planner's value V(z_s, z_g) of reaching it from the current frame
    # is at least this, skipping the subgoals left (not in the paper or the released code; None, the
    # default: every subgoal runs to its timeout). With the reward -1 a step and discount gamma,
    # V = -(1 - gamma^k) / (1 - gamma) k steps from the goal: -10 is about 11 steps at gamma 0.98
    handover_value: float | None = None
    seed: int = 0  # the planner's own random generator, reset by policy.reset() (deterministic plans)
    # score transitions with a planning value function of their own, trained like V plus negative goals
    # (another sample's goal) pushed below negative_value (released code: true, -50). A training-time choice:
    # the planning V is trained during pre-training.
    separate_value: bool = False
    negative_value: float = -50.0  # where separate_value pushes negative goals' value (released code: -50)
    # subgoals on the data (not in the paper or the released code): "none" (default, the paper): a subgoal is
    # wherever the affordance model's rollout puts it, which on small data lies far from any dataset frame;
    # "plan": each optimized subgoal is replaced by the nearest (in mu_z) of the dataset frames the checkpoint
    # keeps (data_frames); "steps": so is every rollout step, so MPPI scores chains of dataset frames. Acting
    # only: any checkpoint that keeps frames can plan either way.
    snap: str = "none"
    # dataset frames a checkpoint keeps for snap: their VQ-VAE codes, a fixed sample drawn when the latent
    # stage starts (a training-time choice; 4096 frames of 12x12 codes take 2.4 MB)
    data_frames: int = 4096

    def __post_init__(self):
        check(
            self.num_samples >= 1,
            "policy.planner.num_samples",
            self.num_samples,
            "must be >= 1 (paper: 1024)",
        )
        check(
            self.num_subgoals >= 1,
            "policy.planner.num_subgoals",
            self.num_subgoals,
            "must be >= 1 (paper: 4)",
        )
        check(
            bool(self.noise_scales) and min(self.noise_scales) >= 0,
            "policy.planner.noise_scales",
            self.noise_scales,
            "must list one or more stds >= 0, one per MPPI round (paper: [1, 0.5, 0.2, 0.1, 0.1])",
        )
        check(
            len(self.eta) == 3 and min(self.eta) >= 0,
            "policy.planner.eta",
            self.eta,
            "must hold three weights >= 0, (eta_1, eta_2, eta_3) of Eq. 5 (paper: [1, 1, 0.1])",
        )
        check(
            self.v_min <= self.v_max,
            "policy.planner.v_min",
            self.v_min,
            f"must be <= --policy.planner.v_max={self.v_max}",
        )
        check(self.cost in ("paper", "released"), "policy.planner.cost", self.cost, "use paper or released")
        snaps = ("none", "plan", "steps")
        check(self.snap in snaps, "policy.planner.snap", self.snap, f"use one of {', '.join(snaps)}")
        check(self.data_frames >= 0, "policy.planner.data_frames", self.data_frames, "must be >= 0")
        check(
            self.reach_metric in ("none", "l2", "cosine"),
            "policy.planner.reach_metric",
            self.reach_metric,
            "use none, l2 or cosine",
        )
        check(self.reach_threshold > 0, "policy.planner.reach_threshold", self.reach_threshold, "must be > 0")
        check(
            self.timeout is None or self.timeout >= 1,
            "policy.planner.timeout",
            self.timeout,
            "must be >= 1 step, or null for affordance.dt",
        )
        check(
            self.handover_value is None or self.handover_value <= 0,
            "policy.planner.handover_value",
            self.handover_value,
            "must be <= 0 (V is never above 0 with the reward -1 a step), or null to follow every subgoal",
        )
        check(
            self.temperature >= 0,
            "policy.planner.temperature",
            self.temperature,
            "must be >= 0 (0 keeps only the best sample)",
        )


def mppi(
    cost_fn,
    init: Tensor,
    noise_scales: list[float],
    temperature: float,
    generator: torch.Generator | None = None,
) -> tuple[Tensor, Tensor]:
    """Minimize ``cost_fn`` over code sequences by model predictive path integral refinement.

    ``init``: (B, N, K, U) samples of the first round; ``cost_fn``: (B, N, K, U) -> (B, N).
    Each later round samples ``mean + scale * eps`` around the weighted mean of the previous round, with
    weights softmax(-cost / temperature) (the single best sample when ``temperature == 0``).
    Returns the final mean (B, K, U) and its cost (B,).
    """

    def refine(u: Tensor) -> Tensor:  # (B, N, K, U) -> the importance-weighted mean (B, K, U)
        cost = cost_fn(u)
        if temperature > 0:
            return torch.einsum("bn,bnku->bku", torch.softmax(-cost / temperature, dim=1), u)
        return u[torch.arange(u.shape[0]), cost.argmin(1)]

    mean = refine(init)
    for scale in noise_scales:
        noise = torch.randn(init.shape, generator=generator, device=init.device, dtype=init.dtype)
        mean = refine(mean[:, None] + scale * noise)
    return mean, cost_fn(mean[:, None])[:, 0]


class SubgoalPlanner:
    """Plans K subgoals from z_0 toward z_g with the affordance model and the value function (Eq. 5).

    ``affordance`` provides ``u_dim`` and ``rollout(z0, u)``: (B, Z), (B, N, K, U) -> the K recursive
    proposals (B, N, K, Z); ``value`` provides ``chain(z0, subgoals)`` -> V(z_{k-1}, z_k) (B, N, K) and, for
    the released cost, ``value(z, z_goal)`` -> V(z, z_goal)
    (:class:`~lerobot_flap.nets.affordance.AffordanceCVAE` and :class:`~lerobot_flap.nets.iql.ValueNet`).
    """

    def __init__(self, affordance, value, cfg: PlannerConfig):
        self.affordance, self.value, self.cfg = affordance, value, cfg

    def cost(self, z0: Tensor, z_goal: Tensor, u: Tensor, data: Tensor | None = None) -> Tensor:
        """The cost of each candidate, (B, Z), (B, Z), (B, N, K, U) -> (B, N), with ``V_k = V(z_{k-1}, z_k)``.

        ``paper`` (Eq. 5): ``||z_g - z_K|| + sum_k [eta_1 (V_min - V_k)^+ + eta_2 (V_k - V_max)^+ - eta_3 log
        p(u_k)]``. ``released`` (the released code's ``l2_vf``): ``||z_g - z_K|| - V(z_K, z_g) + sum_{k in {1,
        K}} [eta_1 (V_min - V_k)^+ + eta_2 (V_k - V_max)^+] + eta_3 sum_k ||u_k||^2``. With ``data`` (M, Z)
        every rollout step is snapped to its nearest row (``snap="steps"``)."""
        eta1, eta2, eta3 = self.cfg.eta
        released = self.cfg.cost == "released"
        subgoals = self.affordance.rollout(z0, u, _snapping_to(data))  # (B, N, K, Z)
        v = self.value.chain(z0, subgoals)  # (B, N, K)
        if released and v.shape[-1] > 1:
            v = v[..., [0, -1]]  # the released code bounds the first and the last transition only
        below, above = (self.cfg.v_min - v).clamp_min(0), (v - self.cfg.v_max).clamp_min(0)
        in_range = (eta1 * below + eta2 * above).sum(-1)
        last = subgoals[:, :, -1]
        distance = (z_goal[:, None] - last).norm(dim=-1)
        if released:
            to_goal = self.value(last, z_goal[:, None].expand_as(last))
            return distance - to_goal + in_range + eta3 * u.pow(2).sum((-1, -2))
        log_prior = -0.5 * u.pow(2).sum(-1) - 0.5 * u.shape[-1] * math.log(2 * math.pi)  # (B, N, K)
        return distance + in_range - eta3 * log_prior.sum(-1)

    @torch.no_grad()
    def plan(
        self,
        z0: Tensor,
        z_goal: Tensor,
        generator: torch.Generator | None = None,
        data: Tensor | None = None,
    ) -> Tensor:
        """Subgoals to execute, (B, K, Z): the optimized plan with its last subgoal replaced by z_g. ``data``
        (M, Z): the dataset latents that ``cfg.snap`` puts the subgoals on."""
        cfg = self.cfg
        check(
            cfg.snap == "none" or data is not None and len(data) > 0,
            "policy.planner.snap",
            cfg.snap,
            "needs dataset latents to snap to, and none were given",
        )
        shape = (z0.shape[0], cfg.num_samples, cfg.num_subgoals, self.affordance.u_dim)
        init = torch.randn(shape, generator=generator, device=z0.device, dtype=z0.dtype)
        steps = data if cfg.snap == "steps" else None
        cost = partial(self.cost, z0, z_goal, data=steps)
        u, _ = mppi(cost, init, cfg.noise_scales, cfg.temperature, generator)
        subgoals = self.affordance.rollout(z0, u[:, None], _snapping_to(steps))[:, 0]
        if cfg.snap == "plan":
            subgoals = nearest_rows(subgoals, data)
        subgoals[:, -1] = z_goal
        return subgoals


def _snapping_to(data: Tensor | None):
    """The rollout projection that snaps each step to its nearest row of ``data``; None without data."""
    return None if data is None else partial(nearest_rows, data=data)


def nearest_rows(z: Tensor, data: Tensor) -> Tensor:
    """Each vector of ``z`` (..., Z) replaced by its nearest row of ``data`` (M, Z) in L2."""
    flat = z.reshape(-1, z.shape[-1])
    score = data.pow(2).sum(-1) - 2 * flat @ data.T  # ||d||^2 - 2 z.d: the distance's order, without ||z||^2
    return data[score.argmin(-1)].reshape(z.shape)
