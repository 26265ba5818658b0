"""FLAP's configuration: one small dataclass per component, composed into ``FLAPConfig``.

Defaults follow the paper (Fang et al., CoRL 2022, appendix B). Where the authors' released code
(kuanfang/flap) used a different value, the field's comment says so; pass that value on the command line
to reproduce it, e.g. ``--policy.encoder.latent_dim=64 --policy.encoder.vib_alpha=0.1``. Fields the
paper leaves unspecified take the released code's value.

Every field is reachable from LeRobot's CLI: ``--policy.<field>`` or ``--policy.<component>.<field>``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import NormalizationMode, PreTrainedConfig
from lerobot.configs.types import FeatureType
from lerobot.optim import AdamConfig
from lerobot.optim.schedulers import CosineAnnealingWithWarmupSchedulerConfig
from lerobot.utils.constants import OBS_STATE

from .errors import UsageError, check
from .planner import PlannerConfig

GOAL_IMAGE_KEY = "observation.images.goal"
"""Where the goal image arrives at ``select_action`` (from the ``flap_metaworld`` env or the caller)."""


def check_widths(widths: list[int], flag: str) -> None:
    check(
        bool(widths) and min(widths) >= 1,
        flag,
        widths,
        "must list one or more layer widths >= 1, e.g. '[128, 128]'",
    )


@dataclass
class BackboneConfig:
    """VQ-VAE backbone (van den Oord et al. 2017), trained first on the offline images, then frozen.

    For 48 px images it downsamples 4x to a 12x12 grid of ``embedding_dim``-d codes: 5x12x12 = 720
    features, 144 codebook indices per frame (what the feature cache stores).
    """

    num_embeddings: int = 512  # codebook size K (paper and released code: 512)
    embedding_dim: int = 5  # code dimension D (released code: 5)
    hidden_channels: int = 128  # conv width (released code: 128); a CPU demo can use 32
    num_residual_layers: int = 3  # residual blocks in encoder and decoder (released code: 3)
    residual_channels: int = 64  # hidden width of each residual block (released code: 64)
    commitment_cost: float = 0.25  # beta of the VQ-VAE commitment term (VQ-VAE paper: 0.25)
    steps: int = 20_000  # optimizer steps of the backbone stage, counted from the start of the run
    lr: float = 3e-4  # Adam learning rate of the backbone's parameter group
    # A local FLAP checkpoint (its pretrained_model folder) whose trained VQ-VAE this run reuses, with
    # steps=0: its weights are loaded before the first step, so latent-stage variants (methods, VIB alphas)
    # share one backbone instead of each training its own. The sizes above must be the checkpoint's.
    init_from: str | None = None

    def __post_init__(self):
        check(
            self.init_from is None or self.steps == 0,
            "policy.backbone.init_from",
            self.init_from,
            f"reuses a trained backbone: pass --policy.backbone.steps=0 with it (not {self.steps})",
        )
        for name in ("embedding_dim", "hidden_channels", "residual_channels"):
            check(getattr(self, name) >= 1, f"policy.backbone.{name}", getattr(self, name), "must be >= 1")
        check(
            1 <= self.num_embeddings <= 32767,
            "policy.backbone.num_embeddings",
            self.num_embeddings,
            "must be in 1..32767 (the feature cache stores codes as int16); the paper uses 512",
        )
        check(
            self.num_residual_layers >= 0,
            "policy.backbone.num_residual_layers",
            self.num_residual_layers,
            "must be >= 0",
        )
        check(
            self.commitment_cost >= 0, "policy.backbone.commitment_cost", self.commitment_cost, "must be >= 0"
        )
        check(
            self.steps >= 0,
            "policy.backbone.steps",
            self.steps,
            "must be >= 0 (0 skips the backbone stage; it must then be loaded from a checkpoint)",
        )
        check(self.lr > 0, "policy.backbone.lr", self.lr, "must be > 0")


@dataclass
class EncoderConfig:
    """The lossy state encoder phi(z | s): FC layers on the frozen VQ-VAE features, giving the mean and
    std of z, with a variational information bottleneck KL(phi(z|s) || N(0, I)) weighted by alpha (Eq. 2).
    """

    latent_dim: int = 128  # dim of z (paper: 128; released code: 64)
    hidden_dims: list[int] = field(default_factory=lambda: [128, 128])  # paper and released code: [128, 128]
    vib_alpha: float = 0.01  # alpha in Eq. 2 (paper: 0.01, best of a 0..10 sweep; released code: 0.1)
    # alpha ramps linearly from 0 over this many latent-stage steps (0: full from the first, as in the paper
    # and the released code). Until the value has spread, the KL is the strongest signal the encoder gets:
    # at 0.1 and 1.0 the latent collapsed to the prior for all of a 20k-step stage (results/heldout_vib).
    # Not shown to help yet: with a 10k-step ramp, viewpoint-randomized data collapsed anyway
    # (results/heldout_viewpoints).
    vib_warmup_steps: int = 0
    # Initial log sigma_z, the bias of the log-std head (0: sigma ~1, PyTorch's default init, as the released
    # code has it). At sigma ~1 a sample's noise (norm ~11 over 128 dims) swamps a fresh mu's spread over
    # frames (~0.7): V and Q read noise and the value stays flat until the encoder shrinks sigma, which on
    # viewpoint-randomized data it never did in 60k latent steps. From exp(-3) the value spread within 5k
    # steps there, and the KL raised sigma again as far as the RL losses allowed (results/encoder_sigma).
    init_log_std: float = -3.0
    min_log_std: float = -10.0  # lower clamp of log sigma_z, for numerical safety
    max_log_std: float = 2.0  # upper clamp of log sigma_z
    use_mean_for_targets: bool = True  # bootstrap targets and acting use mu_z, not a sample (released code)
    # The encoder's input is standardized per feature with the offline data's statistics; each std is floored
    # at this fraction of the mean std, so features constant in the data cannot blow up on unseen images.
    input_std_floor: float = 0.1

    def __post_init__(self):
        check(self.latent_dim >= 1, "policy.encoder.latent_dim", self.latent_dim, "must be >= 1 (paper: 128)")
        check_widths(self.hidden_dims, "policy.encoder.hidden_dims")
        check(self.vib_alpha >= 0, "policy.encoder.vib_alpha", self.vib_alpha, "must be >= 0 (paper: 0.01)")
        check(
            self.vib_warmup_steps >= 0,
            "policy.encoder.vib_warmup_steps",
            self.vib_warmup_steps,
            "must be >= 0 steps (0: no warm-up)",
        )
        check(
            self.min_log_std <= self.init_log_std <= self.max_log_std,
            "policy.encoder.init_log_std",
            self.init_log_std,
            f"must lie in [min_log_std, max_log_std] = [{self.min_log_std}, {self.max_log_std}]",
        )
        check(
            self.min_log_std < self.max_log_std,
            "policy.encoder.min_log_std",
            self.min_log_std,
            f"must be below --policy.encoder.max_log_std={self.max_log_std}",
        )
        check(
            0.0 < self.input_std_floor <= 1.0,
            "policy.encoder.input_std_floor",
            self.input_std_floor,
            "must be in (0, 1]",
        )

    def alpha_at(self, latent_step) -> float:
        """The VIB weight after ``latent_step`` latent-stage updates (``vib_warmup_steps``' ramp); an int or a
        0-d tensor, read only during a warm-up (reading a GPU tensor waits for the queued kernels)."""
        if self.vib_warmup_steps == 0:
            return self.vib_alpha
        return self.vib_alpha * min(1.0, max(0, int(latent_step)) / self.vib_warmup_steps)


@dataclass
class IQLConfig:
    """Goal-conditioned implicit Q-learning (Kostrikov et al. 2021) on [z_s, z_g]."""

    discount: float = 0.995  # gamma (paper: unspecified; released code: 0.995)
    expectile: float = 0.8  # tau of the expectile V loss (released code: 0.8; IQL paper: 0.7-0.9)
    awr_beta: float = 0.01  # AWR weights exp(A / beta) (released code: 0.01, i.e. inverse temperature 100)
    awr_max_weight: float = 100.0  # clip of the AWR weights (released code: 100)
    # layer widths of Q, V and pi (paper: 128; released code: [256, 256])
    hidden_dims: list[int] = field(default_factory=lambda: [128, 128])
    target_update_rate: float = 0.05  # Polyak rate of the twin target Q networks (released code: 0.05)
    clamp_value_targets: bool = True  # clamp V / Q targets to [-1/(1-gamma), 0] (released code)
    # pi is trained on mu_z, what it acts on (true), or on a sample of z (false: the paper and the released
    # code). Trained on samples it regresses the actions expected under the bottleneck's noise (std ~0.33 a
    # dimension here), which blurs the goal and shrinks actions toward the mean. Measured on one backbone
    # with lerobot-eval (results/goal_settle): success on mu_z vs samples: reach 0.70 vs 0.55,
    # drawer-close 1.00 vs 0.15.
    actor_reads_mean: bool = True
    # Decay of an exponential moving average of pi's weights, which then acts in pi's place (in lerobot-eval
    # and when fine-tuning explores); pi itself is trained as before. 0: off, pi acts (the paper, the released
    # code). 0.999 averages pi over about its last 1,000 updates.
    actor_ema: float = 0.0
    policy_init_log_std: float = 0.0  # initial state-independent log std of pi
    policy_min_log_std: float = -5.0  # lower clamp of pi's log std
    policy_max_log_std: float = 2.0  # upper clamp of pi's log std
    # How the sparse reward (0 when the goal is reached, else -1) is decided for a relabeled goal:
    #   "next_frame": reached iff the relabeled goal is the transition's next frame s_{t+1} (hindsight rule);
    #   "feature_distance": reached iff the L2 distance of the VQ-VAE features of s_{t+1} and g is below
    #   feature_distance_threshold. A reached goal also ends the bootstrap (done).
    reward_rule: str = "next_frame"
    # None: set at the start of the latent stage to the median distance between consecutive frames' features
    # in the data, where they differ (logged, and kept in the checkpoint's config). The released code's 3.0
    # is on its own VQ-VAE's scale: on this one's (48 px, codes of norm ~0.3) it counts more than 19 in 20
    # relabeled goals reached.
    feature_distance_threshold: float | None = None

    def __post_init__(self):
        check(0.0 < self.discount < 1.0, "policy.iql.discount", self.discount, "must be in (0, 1)")
        check(0.0 < self.expectile < 1.0, "policy.iql.expectile", self.expectile, "must be in (0, 1)")
        check(
            self.awr_beta > 0,
            "policy.iql.awr_beta",
            self.awr_beta,
            "must be > 0 (small: strong advantage weighting; 1000: plain goal-conditioned BC)",
        )
        check(self.awr_max_weight > 0, "policy.iql.awr_max_weight", self.awr_max_weight, "must be > 0")
        check_widths(self.hidden_dims, "policy.iql.hidden_dims")
        check(
            0.0 < self.target_update_rate <= 1.0,
            "policy.iql.target_update_rate",
            self.target_update_rate,
            "must be in (0, 1]",
        )
        check(
            0.0 <= self.actor_ema < 1.0,
            "policy.iql.actor_ema",
            self.actor_ema,
            "must be in [0, 1) (0: off; e.g. 0.999)",
        )
        check(
            self.policy_min_log_std <= self.policy_init_log_std <= self.policy_max_log_std,
            "policy.iql.policy_init_log_std",
            self.policy_init_log_std,
            f"must lie in [policy_min_log_std, policy_max_log_std] = "
            f"[{self.policy_min_log_std}, {self.policy_max_log_std}]",
        )
        check(
            self.reward_rule in ("next_frame", "feature_distance"),
            "policy.iql.reward_rule",
            self.reward_rule,
            "use next_frame or feature_distance",
        )
        check(
            self.feature_distance_threshold is None or self.feature_distance_threshold > 0,
            "policy.iql.feature_distance_threshold",
            self.feature_distance_threshold,
            "must be > 0 (or unset: calibrated to the data)",
        )


@dataclass
class AffordanceConfig:
    """The lossy affordance model: a CVAE m(z' | z, u) with encoder q(u | z, z') in z space (Eq. 3)."""

    latent_dim: int = 8  # dim of the latent code u (paper: 8)
    hidden_dims: list[int] = field(default_factory=lambda: [128, 128])  # encoder and decoder (paper: 128)
    beta: float = 0.1  # weight of KL(q(u|z,z') || p(u)) (paper: 0.1)
    dt: int = 30  # Delta t between z and z' (paper: 30 in sim, 20 on the real robot)
    predict_delta: bool = False  # decoder predicts z' - z instead of z' (released code: True)
    # The prediction's error: "kl", KL(m(z' | z, u) || phi(z' | s')) (paper Eq. 3); "smooth_l1", a smooth-L1
    # error of m's mean to phi's mean, summed over z (released code). The planner samples u from N(0, I);
    # affordance/u_std (the spread of q(u | z, z')'s means over a batch) near 1 says q matches that prior.
    # results/affordance_loss: with 128-d z, "kl" at beta 0.1 spreads the codes 3-5x wider than the prior, so
    # prior codes decode off the data; "smooth_l1" at beta 1 decodes nearer it; the default stays the paper's.
    recon: str = "kl"

    def __post_init__(self):
        check(
            self.latent_dim >= 1, "policy.affordance.latent_dim", self.latent_dim, "must be >= 1 (paper: 8)"
        )
        check_widths(self.hidden_dims, "policy.affordance.hidden_dims")
        check(self.beta >= 0, "policy.affordance.beta", self.beta, "must be >= 0 (paper: 0.1)")
        check(self.dt >= 1, "policy.affordance.dt", self.dt, "must be >= 1 frame (paper: 30 in sim)")
        check(
            self.recon in ("kl", "smooth_l1"),
            "policy.affordance.recon",
            self.recon,
            "use kl (paper) or smooth_l1 (released code)",
        )


@dataclass
class RelabelConfig:
    """Hindsight goal relabeling over LeRobotDataset episodes (offline pre-training)."""

    next_state_fraction: float = 0.1  # share of goals that are s_{t+1} (released code: 0.1)
    # The rest (0.9) is uniform over the remaining frames t+1 .. T-1 of the same episode.

    def __post_init__(self):
        check(
            0.0 <= self.next_state_fraction <= 1.0,
            "policy.relabel.next_state_fraction",
            self.next_state_fraction,
            "must be in [0, 1]",
        )


@PreTrainedConfig.register_subclass("flap")
@dataclass
class FLAPConfig(PreTrainedConfig):
    """Configuration of FLAP (Fine-Tuning with Lossy Affordance Planner, Fang et al. CoRL 2022).

    One ``lerobot-train`` run trains all of FLAP in two stages: the VQ-VAE backbone for
    ``backbone.steps`` optimizer steps, then (with the backbone frozen and its features of every dataset
    frame cached) the VIB encoder, goal-conditioned IQL and the affordance CVAE for the remaining
    ``--steps``. The training batch size is LeRobot's ``--batch_size`` (paper: 128; released code: 256).
    Each field's comment is its ``--help`` line.
    """

    image_key: str | None = None  # the camera the encoder sees (default: the dataset's only or first image)
    # side of the square image the encoder sees; images are resized in the preprocessor (paper: 48 in sim, 128
    # on the real robot; released code: 48 everywhere). Must be divisible by 4.
    image_size: int = 48

    backbone: BackboneConfig = field(default_factory=BackboneConfig)
    encoder: EncoderConfig = field(default_factory=EncoderConfig)
    iql: IQLConfig = field(default_factory=IQLConfig)
    affordance: AffordanceConfig = field(default_factory=AffordanceConfig)
    relabel: RelabelConfig = field(default_factory=RelabelConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    # at select_action, pursue subgoals planned by MPPI (true) or the final goal directly (false: the paper's
    # Model-Free baseline)
    use_planner: bool = True
    # The actor also reads the robot's proprioceptive state (``observation.state``, standardized) beside z_s
    # and z_g. Not in the paper, whose policy sees images only; Q, V, the affordance model and the planner
    # stay in the lossy latent space (subgoals have no state). See the README's "Where learning stands" for
    # its effect.
    use_state: bool = False

    optimizer_lr: float = 3e-4  # Adam learning rate of the encoder, IQL and affordance parameters (paper)
    optimizer_grad_clip_norm: float = 0.0  # LeRobot's gradient clipping (0 disables it)
    # "constant" (the paper and the released code) or "cosine": both groups' learning rates annealed to 0 by
    # the last of --steps (LeRobot's cosine_annealing_with_warmup, no warmup), as IQL (Kostrikov et al. 2021)
    # anneals its actor's
    optimizer_lr_schedule: str = "constant"
    n_action_steps: int = 1  # actions run per policy query (LeRobot's field); FLAP acts one step at a time: 1

    # LeRobot's EpisodeAwareSampler never samples the last frame of an episode as s_t, so s_{t+1} exists.
    drop_n_last_frames: int = 1

    # LeRobot's normalization per feature type: images as they are (the VQ-VAE reads pixels in [0, 1]), the
    # state standardized, actions scaled to [-1, 1] (pi's tanh range)
    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.IDENTITY,
            "STATE": NormalizationMode.MEAN_STD,
            "ACTION": NormalizationMode.MIN_MAX,
        }
    )

    def __post_init__(self):
        super().__post_init__()
        check(
            self.image_size >= 8 and self.image_size % 4 == 0,
            "policy.image_size",
            self.image_size,
            "must be a multiple of 4 and >= 8 (the VQ-VAE downsamples 4x); e.g. 48 (the paper's sim size)",
        )
        check(self.optimizer_lr > 0, "policy.optimizer_lr", self.optimizer_lr, "must be > 0 (paper: 3e-4)")
        check(
            self.optimizer_grad_clip_norm >= 0,
            "policy.optimizer_grad_clip_norm",
            self.optimizer_grad_clip_norm,
            "must be >= 0 (0 disables clipping)",
        )
        check(
            self.optimizer_lr_schedule in ("constant", "cosine"),
            "policy.optimizer_lr_schedule",
            self.optimizer_lr_schedule,
            "must be 'constant' (paper) or 'cosine'",
        )
        check(
            self.n_action_steps == 1,
            "policy.n_action_steps",
            self.n_action_steps,
            "FLAP acts one step at a time: use 1",
        )
        check(
            self.drop_n_last_frames >= 1,
            "policy.drop_n_last_frames",
            self.drop_n_last_frames,
            "must be >= 1 so that every sampled frame has a next frame",
        )

    # --- LeRobot's abstract members -------------------------------------------------------------------

    def get_optimizer_preset(self) -> AdamConfig:
        return AdamConfig(lr=self.optimizer_lr, grad_clip_norm=self.optimizer_grad_clip_norm)

    def get_scheduler_preset(self) -> CosineAnnealingWithWarmupSchedulerConfig | None:
        if self.optimizer_lr_schedule == "cosine":
            return CosineAnnealingWithWarmupSchedulerConfig(num_warmup_steps=0)
        return None

    def validate_features(self) -> None:
        """Pick and check the encoder's camera. Runs once the dataset's or env's features are known."""
        images = [
            k
            for k, ft in self.input_features.items()
            if ft.type is FeatureType.VISUAL and k != GOAL_IMAGE_KEY
        ]
        if self.image_key is None:
            if not images:
                raise UsageError(
                    "FLAP needs an image observation, but the features have none: "
                    f"{sorted(self.input_features)}. Use a dataset with an image feature."
                )
            self.image_key = images[0]
        elif self.image_key not in self.input_features:
            raise UsageError(
                f"policy.image_key={self.image_key!r} is not a feature of the dataset. "
                f"Available image features: {images}; all features: {sorted(self.input_features)}. "
                "Set --policy.image_key to one of the image features."
            )
        elif self.input_features[self.image_key].type is not FeatureType.VISUAL:
            raise UsageError(
                f"policy.image_key={self.image_key!r} is a {self.input_features[self.image_key].type.value} "
                f"feature, not an image. Image features: {images}."
            )
        if self.use_state:
            state = self.input_features.get(OBS_STATE)
            check(
                state is not None and state.type is FeatureType.STATE and len(state.shape) == 1,
                "policy.use_state",
                "true",
                f"needs a flat {OBS_STATE!r} feature, but the features are "
                f"{sorted(self.input_features)}; pass --policy.use_state=false",
            )
        if "action" not in self.output_features:
            raise UsageError("FLAP needs an 'action' feature of continuous actions.")
        if len(self.action_feature.shape) != 1:
            raise UsageError(f"FLAP needs flat continuous actions, got shape {self.action_feature.shape}.")

    @property
    def observation_delta_indices(self) -> None:
        return None

    @property
    def action_delta_indices(self) -> None:
        return None

    @property
    def reward_delta_indices(self) -> None:
        return None

    # --- helpers -------------------------------------------------------------------------------------

    @property
    def action_dim(self) -> int:
        return self.action_feature.shape[0]

    @property
    def state_dim(self) -> int:
        """Width of the state the actor reads: 0 unless ``use_state``."""
        return self.input_features[OBS_STATE].shape[0] if self.use_state else 0

    @property
    def grid_size(self) -> int:
        """Side of the VQ-VAE code grid (image_size / 4)."""
        return self.image_size // 4

    @property
    def feature_dim(self) -> int:
        """Size of the flattened VQ-VAE features the VIB encoder reads."""
        return self.backbone.embedding_dim * self.grid_size**2
