"""FLAPPolicy: LeRobot's facade over FLAP's networks (paper Fig. 2).

Training runs in two stages inside one ``lerobot-train`` run, switched by the number of optimizer steps:

* steps ``[0, backbone.steps)``: the VQ-VAE backbone learns to reconstruct the batch's images;
* after that the backbone is frozen, its codes for every dataset frame are cached once
  (:mod:`lerobot_flap.data.feature_cache`), and the VIB encoder, goal-conditioned IQL and the affordance
  CVAE train from table lookups by frame index, with goals relabeled in hindsight within each episode.

Acting (``select_action``) encodes the camera image and the goal image ``observation.images.goal`` and
returns the mean action of pi(a | z_s, z_g).
"""

import copy
import logging
import time
from pathlib import Path
from typing import NamedTuple

import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import OBS_STATE
from safetensors.torch import load_file
from torch import Tensor

from .configuration_flap import GOAL_IMAGE_KEY, FLAPConfig
from .data.feature_cache import FeatureCache, load_or_build_feature_cache
from .data.loader import images_no_longer_needed
from .data.offline import OfflineFrames
from .data.relabel import future_partner, sample_goals
from .errors import UsageError
from .latent_update import LatentBatch, frame_codes, latent_batch, latent_stage_losses
from .losses import polyak_update
from .nets import VQVAE, AffordanceCVAE, GaussianActor, TwinQ, ValueNet, VIBEncoder
from .planner import SubgoalPlanner
from .rewards import next_frame_reached, subgoal_reached


class Acted(NamedTuple):
    """One ``FLAPPolicy.act`` call, batched over envs."""

    action: Tensor  # (B, A) normalized
    codes: Tensor  # (B, h, w) the observation's VQ-VAE codes
    target: Tensor  # (B, Z) the latent target pursued: the current subgoal, or the goal without the planner
    z: Tensor  # (B, Z) the observation's mu_z
    z_goal: Tensor  # (B, Z) the goal image's mu_z


def _check_same_cache_on_every_rank(cache: FeatureCache) -> None:
    """Under ``accelerate launch`` every process builds the cache from its own copy of the (DDP-synchronized)
    backbone; they must agree, or the ranks would train on different features."""
    dist = torch.distributed
    if not (dist.is_available() and dist.is_initialized()):
        return
    fingerprints = [None] * dist.get_world_size()
    dist.all_gather_object(fingerprints, cache.fingerprint)
    if len(set(fingerprints)) > 1:
        raise RuntimeError(f"FLAP: the ranks' backbones differ at the cache build: {fingerprints}.")


class FLAPPolicy(PreTrainedPolicy):
    config_class = FLAPConfig
    name = "flap"

    def __init__(self, config: FLAPConfig, dataset_stats=None, dataset_meta=None, **kwargs):
        super().__init__(config)
        config.validate_features()
        self.config = config
        z = config.encoder.latent_dim
        self.backbone = VQVAE(config.backbone)
        self.encoder = VIBEncoder(config.feature_dim, config.encoder)
        self.affordance = AffordanceCVAE(z, config.affordance)
        self.critic = TwinQ(z, config.action_dim, config.iql)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.value = ValueNet(z, config.iql)
        self.actor = GaussianActor(z, config.action_dim, config.iql, state_dim=config.state_dim)
        # iql.actor_ema: a moving average of pi's weights that acts in its place, never trained.
        self.actor_ema = copy.deepcopy(self.actor).requires_grad_(False) if config.iql.actor_ema else None
        # The released code's separate planning value function (planner.separate_value).
        self.planning_value = ValueNet(z, config.iql) if config.planner.separate_value else None
        self.register_buffer("num_updates", torch.zeros((), dtype=torch.long))
        # planner.snap's dataset frames, as VQ-VAE codes, and their count: a fixed shape, since DDP syncs
        # buffers in place, and int32, since neither gloo nor NCCL broadcasts int16
        frames = (config.planner.data_frames, config.grid_size, config.grid_size)
        self.register_buffer("planner_frames", torch.zeros(frames, dtype=torch.int32))
        self.register_buffer("num_planner_frames", torch.zeros((), dtype=torch.long))

        self._frames = OfflineFrames(dataset_meta) if dataset_meta is not None else None
        if self._frames is not None:  # built for training
            self._check_dataset(self._frames)
            if config.backbone.init_from and config.pretrained_path is None:  # a fresh run, not a checkpoint
                self._backbone_from(config.backbone.init_from)
        self._cache: FeatureCache | None = None
        self._first_step_at: float | None = None  # wall clock of this process's first training step
        self._generator: torch.Generator | None = None
        self.planner = SubgoalPlanner(self.affordance, self.planning_value or self.value, config.planner)
        self.reset()

    # --- LeRobot's interface -------------------------------------------------------------------------

    def get_optim_params(self) -> list[dict]:
        """One optimizer, two groups: the backbone (its own lr) and everything trained in the latent stage.

        ``foreach`` makes Adam update each group's many small tensors in one fused call on the CPU too.
        """
        averaged = ("critic_target.", "actor_ema.")
        rest = [p for n, p in self.named_parameters() if not n.startswith(("backbone.", *averaged))]
        return [
            {"params": list(self.backbone.parameters()), "lr": self.config.backbone.lr, "foreach": True},
            {"params": rest, "foreach": True},
        ]

    def reset(self):
        """Called by LeRobot at every episode start: forget the plan (replanned at the next step)."""
        self._plan: Tensor | None = None  # (B, K, Z) subgoals per env
        self._subgoal_index: Tensor | None = None  # (B,) which subgoal each env pursues
        self._steps_on_subgoal: Tensor | None = None  # (B,)
        self._plan_generator: torch.Generator | None = None

    def freeze_planning_value(self) -> None:
        """From now on the planner scores subgoals with the value function as it is now, frozen (fine-tuning's
        default, as in the released code, whose fine-tuning never trains its planning value). Without a
        separate planning value (``planner.separate_value``) a copy of V becomes it, so a checkpoint saved
        after has it and plans the same way."""
        if self.planning_value is None:
            self.planning_value = copy.deepcopy(self.value)
            self.config.planner.separate_value = True
        self.planning_value.requires_grad_(False)
        self.planner.value = self.planning_value

    @property
    def in_backbone_stage(self) -> bool:
        return int(self.num_updates) < self.config.backbone.steps

    def forward(self, batch: dict[str, Tensor], **kwargs) -> tuple[Tensor, dict]:
        """The loss of the current stage and its terms, namespaced for LeRobot's logger."""
        if self._first_step_at is None:
            self._first_step_at = time.perf_counter()
        if self.in_backbone_stage:
            loss, info = self.backbone.loss(batch[self.config.image_key])
            info["flap/stage"] = 0.0
            return loss, info
        loss, info = latent_stage_losses(self, self._latent_batch(batch))
        info["flap/stage"] = 1.0
        return loss, info

    def update(self):
        """After every optimizer step (LeRobot calls it): Polyak-average the target Qs (and pi's moving
        average, ``iql.actor_ema``), count the step."""
        if not self.in_backbone_stage:
            polyak_update(self.critic_target, self.critic, self.config.iql.target_update_rate)
            if self.actor_ema is not None:
                polyak_update(self.actor_ema, self.actor, 1.0 - self.config.iql.actor_ema)
        self.num_updates += 1

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        return self.select_action(batch).unsqueeze(1)

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        """``(B, action_dim)`` mean action of pi(a | z_s, z_target).

        With ``use_planner`` the target is the current planned subgoal of each env (planned at the first
        step after ``reset()``, switched when reached or after ``h`` steps, the final goal last); without,
        it is the goal image's encoding.
        """
        return self.act(batch)[0]

    @torch.no_grad()
    def act(
        self,
        batch: dict[str, Tensor],
        *,
        explore: bool = False,
        std_scale: float = 1.0,
        generator: torch.Generator | None = None,
        planning: Tensor | None = None,
    ) -> Acted:
        """``select_action`` with what online fine-tuning records (``Acted``). ``explore`` samples the
        action from pi, its std scaled by ``std_scale``, instead of taking its mean; ``planning`` (B,) bool,
        with ``use_planner``: the envs that pursue planned subgoals, the others the goal image (default: all
        plan). With ``iql.actor_ema`` pi's moving average acts."""
        image, goal = self._observation_and_goal(batch)
        n = image.shape[0]
        codes = self.backbone.encode_codes(torch.cat([image, goal]))  # (2B, h, w)
        mu = self.encoder(self.backbone.features_from_codes(codes))[0]
        z_s, z_goal = mu[:n], mu[n:]
        target = z_goal
        if self.config.use_planner:
            target = self._current_subgoal(z_s, z_goal)
            if planning is not None:
                target = torch.where(planning[:, None], target, z_goal)
        actor = self.actor if self.actor_ema is None else self.actor_ema
        dist = actor(z_s, target, self._state(batch))
        action = dist.mean
        if explore:
            noise = torch.randn(action.shape, generator=generator, device=action.device)
            action = (action + std_scale * dist.stddev * noise).clamp(-1.0, 1.0)
        return Acted(action, codes[:n], target, z_s, z_goal)

    def plan(self, z0: Tensor, z_goal: Tensor) -> Tensor:
        """(B, K, Z) subgoals from mu_z of the start (B, Z) toward that of the goal (B, Z)."""
        if int(self.num_updates) <= self.config.backbone.steps:
            raise ValueError(
                "This FLAP checkpoint has no trained affordance model or value function (training stopped in "
                f"the backbone stage, {int(self.num_updates)} <= backbone.steps={self.config.backbone.steps} "
                "steps). Train past the backbone stage, or evaluate with --policy.use_planner=false."
            )
        if self._plan_generator is None:
            self._plan_generator = torch.Generator(device=z0.device).manual_seed(self.config.planner.seed)
        data = None if self.config.planner.snap == "none" else self.planner_latents()
        return self.planner.plan(z0, z_goal, self._plan_generator, data)

    @torch.no_grad()
    def planner_latents(self) -> Tensor:
        """(M, Z) mu_z of the dataset frames the checkpoint keeps for ``planner.snap``."""
        n = int(self.num_planner_frames)
        if n == 0:
            raise UsageError(
                f"--policy.planner.snap={self.config.planner.snap}: this checkpoint keeps no dataset frames "
                "to snap subgoals to (trained with --policy.planner.data_frames=0, or before FLAP kept "
                "them); plan with --policy.planner.snap=none, or train it again"
            )
        codes = self.planner_frames[:n].long()
        return self.encoder(self.backbone.features_from_codes(codes))[0]

    def keep_planner_frames(self, cache: FeatureCache) -> None:
        """Keep the codes of a fixed sample of (up to ``planner.data_frames``) cached frames for
        ``planner.snap``: the same frames on every rank, on a resumed run too."""
        pick = _fixed_sample(cache.episode_end > 0, self.config.planner.data_frames)
        self.planner_frames[: len(pick)] = cache.codes[pick].to(self.planner_frames.device)
        self.num_planner_frames.fill_(len(pick))

    def _current_subgoal(self, z_s: Tensor, z_goal: Tensor) -> Tensor:
        """Advance each env's subgoal (reached, timed out, or skipped for the goal by
        ``planner.handover_value``) and return the subgoals to pursue (B, Z)."""
        if self._plan is None or self._plan.shape[0] != z_s.shape[0]:
            self._plan = self.plan(z_s, z_goal)
            self._subgoal_index = torch.zeros(z_s.shape[0], dtype=torch.long, device=z_s.device)
            self._steps_on_subgoal = torch.zeros_like(self._subgoal_index)
        rows = torch.arange(z_s.shape[0], device=z_s.device)
        last = self._plan.shape[1] - 1
        timeout = self.config.planner.timeout or self.config.affordance.dt
        planner = self.config.planner
        reached = subgoal_reached(
            z_s, self._plan[rows, self._subgoal_index], planner.reach_metric, planner.reach_threshold
        )
        switch = (reached | (self._steps_on_subgoal >= timeout)) & (self._subgoal_index < last)
        index = self._subgoal_index + switch.long()
        if planner.handover_value is not None:  # the goal itself looks within reach: pursue it
            index = torch.where(self.planner.value(z_s, z_goal) >= planner.handover_value, last, index)
        switch = index != self._subgoal_index
        self._subgoal_index = index
        self._steps_on_subgoal = torch.where(switch, 1, self._steps_on_subgoal + 1)  # actions toward it
        return self._plan[rows, self._subgoal_index]

    # --- encoding ------------------------------------------------------------------------------------

    def encode_mean(self, images: Tensor) -> Tensor:
        """``(..., 3, H, W)`` images in [0, 1] at ``image_size`` -> ``(..., Z)`` means mu_z of the lossy
        encoder."""
        lead = images.shape[:-3]
        feats = self.backbone.features(images.reshape(-1, *images.shape[-3:]))
        return self.encoder(feats.reshape(*lead, -1))[0]

    def _state(self, batch: dict[str, Tensor]) -> Tensor | None:
        """The standardized proprioceptive state the actor reads with ``use_state`` (B, S), else None."""
        if not self.config.use_state:
            return None
        if OBS_STATE not in batch:
            raise KeyError(
                f"This FLAP checkpoint's actor reads the robot state (policy.use_state): pass it as "
                f"{OBS_STATE!r} (the flap_metaworld env provides it). Observation keys: {sorted(batch)}."
            )
        return batch[OBS_STATE]

    def _observation_and_goal(self, batch: dict[str, Tensor]) -> tuple[Tensor, Tensor]:
        key = self.config.image_key
        if key not in batch:
            raise KeyError(
                f"FLAP acts on the camera {key!r} (policy.image_key), which the observation lacks: "
                f"{sorted(batch)}."
            )
        if GOAL_IMAGE_KEY not in batch:
            raise KeyError(
                f"FLAP is goal-conditioned: pass the goal image as {GOAL_IMAGE_KEY!r} in the observation "
                f"(the flap_metaworld env provides it). Observation keys: {sorted(batch)}."
            )
        image, goal = batch[key], batch[GOAL_IMAGE_KEY]
        if goal.shape != image.shape:
            raise ValueError(
                f"The goal image {GOAL_IMAGE_KEY!r} has shape {tuple(goal.shape)} but the camera image "
                f"{key!r} has {tuple(image.shape)}: render the goal with the same camera and size."
            )
        return image, goal

    # --- the latent stage's data ---------------------------------------------------------------------

    def _check_dataset(self, frames: OfflineFrames) -> None:
        key = self.config.image_key
        if not (frames.has_images(key) or frames.is_video(key)):
            raise UsageError(
                f"--policy.image_key={key}: stored neither as images nor as a video in the dataset; "
                "pick one of its cameras"
            )
        frames.check(dt=self.config.affordance.dt)

    def _backbone_from(self, checkpoint: str) -> None:
        """Load the VQ-VAE weights of another FLAP checkpoint (``backbone.init_from``)."""
        flag = "policy.backbone.init_from"
        weights = Path(checkpoint) / "model.safetensors"
        if not weights.exists():
            raise UsageError(
                f"--{flag}={checkpoint}: holds no model.safetensors; pass a FLAP checkpoint's "
                "pretrained_model folder, e.g. outputs/train/RUN/checkpoints/last/pretrained_model"
            )
        prefix = "backbone."
        state = {k[len(prefix) :]: v for k, v in load_file(str(weights)).items() if k.startswith(prefix)}
        try:
            self.backbone.load_state_dict(state)
        except RuntimeError as e:
            raise UsageError(
                f"--{flag}={checkpoint}: its backbone does not fit this one (set --policy.backbone.* and "
                f"--policy.image_size to the checkpoint's): {str(e).splitlines()[0]}"
            ) from e

    def load_state_dict(self, state_dict, strict: bool = True, assign: bool = False):
        """Also: with ``iql.actor_ema`` on a checkpoint trained without it, pi's average starts at its pi;
        with ``--policy.iql.actor_ema=0`` on one trained with it, pi itself acts (its average is dropped)."""
        self._cache = None  # the backbone may have changed: the cache is rebuilt on the next latent step
        frames = state_dict.get("planner_frames")
        if frames is not None and frames.shape != self.planner_frames.shape:  # kept with other data_frames
            self.planner_frames = torch.zeros_like(frames, device=self.planner_frames.device)
            self.config.planner.data_frames = frames.shape[0]
        averaged = {k for k in state_dict if k.startswith("actor_ema.")}
        if self.actor_ema is None:
            state_dict = {k: v for k, v in state_dict.items() if k not in averaged}
        elif not averaged:
            pi = {k.removeprefix("actor."): v for k, v in state_dict.items() if k.startswith("actor.")}
            state_dict = {**state_dict, **{f"actor_ema.{k}": v for k, v in pi.items()}}
        return super().load_state_dict(state_dict, strict=strict, assign=assign)

    def feature_cache(self) -> FeatureCache:
        """The frozen backbone's codes of every dataset frame: built on first use, after the backbone stage,
        or read from the copy an earlier run kept on disk (:func:`load_or_build_feature_cache`)."""
        if self._cache is None:
            if self._frames is None:
                raise RuntimeError(
                    "FLAP's latent stage trains from the dataset's cached features, but this policy was "
                    "built "
                    "without dataset metadata. Build it through lerobot-train (make_policy with ds_meta)."
                )
            started = time.perf_counter()
            self._cache = load_or_build_feature_cache(
                self.backbone,
                self._frames,
                image_key=self.config.image_key,
                image_size=self.config.image_size,
                device=self.num_updates.device,
            )
            _check_same_cache_on_every_rank(self._cache)
            self._fit_encoder_input(self._cache)
            self._calibrate_feature_distance(self._cache)
            self.keep_planner_frames(self._cache)
            images_no_longer_needed()
            logging.info("FLAP: backbone frozen; training the encoder, IQL and affordance from the cache.")
            backbone_s = started - self._first_step_at if self._first_step_at is not None else 0.0
            # one parseable line (lerobot-flap-reproduce splits a training run's wall time with it)
            cache_s = time.perf_counter() - started
            logging.info(f"FLAP timing: backbone stage {backbone_s:.1f} s, feature cache {cache_s:.1f} s")
        return self._cache

    def _fit_encoder_input(self, cache: FeatureCache, max_frames: int = 20_000) -> None:
        """Standardize the encoder's input with the statistics of (up to ``max_frames``) cached frames,
        unless a checkpoint already fixed them (a resumed run keeps its encoder's input scale)."""
        if self.encoder.input_std.ne(1).any() or self.encoder.input_mean.ne(0).any():
            return
        pick = _fixed_sample(cache.episode_end > 0, max_frames)
        with torch.no_grad():
            feats = self.backbone.features_from_codes(cache.codes[pick].to(self.num_updates.device))
        self.encoder.set_input_statistics(feats)

    def _calibrate_feature_distance(self, cache: FeatureCache, max_frames: int = 20_000) -> None:
        """``iql.reward_rule=feature_distance`` with no threshold set: the median L2 distance between the
        features of (up to ``max_frames``) cached frames and their successors, over the pairs that differ (a
        still scene is not a step), written into the config (so the checkpoint, a resumed run and fine-tuning
        keep it). The same frames on every rank: the same value."""
        iql = self.config.iql
        if iql.reward_rule != "feature_distance" or iql.feature_distance_threshold is not None:
            return
        has_next = torch.arange(cache.num_frames) + 1 < cache.episode_end
        pick = _fixed_sample(has_next, max_frames)
        device = self.num_updates.device
        with torch.no_grad():
            feats = self.backbone.features_from_codes(cache.codes[torch.stack([pick, pick + 1])].to(device))
        step = (feats[0] - feats[1]).norm(dim=-1)
        moved = step[step > 0]
        if len(moved) == 0:
            raise UsageError(
                "--policy.iql.reward_rule=feature_distance: the VQ-VAE gives every frame and its successor "
                "the same features, so no distance can be calibrated; train the backbone longer "
                "(--policy.backbone.steps) or set --policy.iql.feature_distance_threshold"
            )
        iql.feature_distance_threshold = float(f"{moved.median().item():.6g}")
        logging.info(
            f"FLAP: --policy.iql.feature_distance_threshold={iql.feature_distance_threshold} (the median "
            f"distance between consecutive frames' features where they differ, {len(moved)} of {len(pick)})"
        )

    def _latent_batch(self, batch: dict[str, Tensor]) -> LatentBatch:
        """Relabel goals for the batch's frames and look their features up in the cache."""
        cache = self.feature_cache()
        if self._generator is None:  # seeded from LeRobot's per-process seed
            self._generator = torch.Generator().manual_seed(int(torch.randint(2**62, ()).item()))
        index = batch["index"].long().cpu()
        end = cache.episode_end
        mask = (index + 1 < end[index]).float()  # a frame with a successor (LeRobot drops the last ones)
        index = torch.where(mask.bool(), index, end[index] - 2)
        goal, _ = sample_goals(
            index, end, next_fraction=self.config.relabel.next_state_fraction, generator=self._generator
        )
        future, aff_mask = future_partner(index, end, self.config.affordance.dt)
        device = batch["action"].device
        return latent_batch(
            self.backbone,
            frame_codes(cache.codes, index, goal, future).to(device),
            action=batch["action"],
            goal_is_next=next_frame_reached(goal, index + 1).to(device),
            mask=mask.to(device),
            affordance_mask=aff_mask.to(device),
            state=self._state(batch),
        )


def _fixed_sample(mask: Tensor, max_frames: int) -> Tensor:
    """Up to ``max_frames`` of the frame indices where ``mask`` (N,) holds, in a fixed random order: the
    same frames on every rank and every run."""
    index = torch.nonzero(mask).squeeze(1)
    return index[torch.randperm(len(index), generator=torch.Generator().manual_seed(0))[:max_frames]]
