"""The settings of ``lerobot-flap-finetune`` (``FinetuneConfig``), checked before any work."""

import json
from dataclasses import dataclass, field
from pathlib import Path

import draccus
from lerobot.configs import parser
from lerobot.configs.default import WandBConfig
from lerobot.configs.policies import PreTrainedConfig
from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
from lerobot.envs import EnvConfig

from ..args import EpisodesDatasetArg
from ..envs.configs import FLAPMetaWorldEnvConfig
from ..errors import check, check_dataset_root, check_flap_checkpoint, check_same_plan
from .tuner import Mixing

SELECTION_FILE = "selection.json"  # <output_dir>/selection.json: a run's choice among --candidates


@dataclass
class FinetuneConfig:
    """Online fine-tuning of a pre-trained FLAP checkpoint with planned subgoals (each field's comment is its
    ``--help`` line; the flags are flat, ``--offline_fraction=0.4``).

    pi's update: AWR at the checkpoint's ``policy.iql.awr_beta`` (pre-training's 0.01, the released code's
    choice), or ``--policy.iql.awr_beta``. On the held-out drawer-open-v3@corner3
    (configs/reproduce_viewpoints.json, three training seeds, 50 online episodes, the planner's value frozen)
    FLAP fine-tunes to 52.7 of 100 at 0.01 against 34.7 at 1.0, and Model-Free to 4.7 against 53.3
    (results/finetune_beta): fine-tuning Model-Free, pass 1.0.
    """

    # the pre-trained FLAP checkpoint, --policy.path=<folder or hub id> (--policy.<field> overrides a field)
    policy: PreTrainedConfig | None = None
    # the offline data mixed into every batch (the pre-training dataset)
    dataset: EpisodesDatasetArg = field(default_factory=EpisodesDatasetArg)
    # the target task: --env.type=flap_metaworld --env.task=... --env.camera=...
    env: EnvConfig = field(default_factory=FLAPMetaWorldEnvConfig)
    online_episodes: int = 200  # episodes of online interaction
    n_envs: int = 5  # envs collecting in parallel (vectorized)
    use_async_envs: bool = False  # each env in its own process (gymnasium's AsyncVectorEnv)
    updates_per_step: float = 1.0  # gradient steps per env step
    eval_every: int = 10  # online episodes between evaluations
    eval_episodes: int = 10  # seeded episodes per evaluation
    # the planner in the in-run evaluations: null (default) as the policy explores (--policy.use_planner);
    # false, pi aimed at the goal image alone, as the released code evaluates FLAP's fine-tuning (its README's
    # fine-tuning command sets eval fraction_planning=0.0 while exploration plans every episode)
    eval_use_planner: bool | None = None
    save_every: int = 50  # online episodes between checkpoints
    # the factor on pi's std when exploring (1: sample pi, the paper; 0: pi's mean)
    explore_std_scale: float = 1.0
    # the share of exploring episodes that follow planned subgoals, each episode drawn at random; the others
    # pursue the goal image alone (released code: fraction_planning, 1.0 in its exploration). Only with
    # --policy.use_planner=true
    fraction_planning: float = 1.0
    batch_size: int = 256  # samples per update (paper: 128; released code: 256)
    offline_fraction: float = 0.6  # the share of a batch from the offline dataset (paper: 0.6; released: 0.4)
    # the share of online samples whose goal is s_{t+1}; goal_future_fraction, a future frame of the episode;
    # the rest (default 0.3) the commanded (sub)goal (paper: 30 of 100 ground truth, 70 relabeled)
    goal_next_fraction: float = 0.1
    goal_future_fraction: float = 0.6  # the share of online samples whose goal is a future frame
    # eps of the online reward, r = 0 if cos(mu_{s'}, z_g) >= eps else -1: 0.99, not the released code's
    # 0.95, and episodes run on past the env's first success unless --env.terminate_on_success=true: the
    # goal image shows the state env.goal_settle_steps after the expert's first success, and an episode cut at
    # its own first success never gets there. On the held-out drawer-open-v3@corner3, 50 exploring episodes of
    # a checkpoint that solves 24 of 50 evaluation episodes (17 solved): cut at success, the episode's highest
    # cos(mu_z, goal) told solved from failed with an AUC of 0.86, and the reward at 0.95 fired in 18 of the
    # 33 failed episodes; run on, the AUC is 0.99, and at 0.99 the reward fires in 16 of 17 solved and 0 of 33
    # failed (results/reward_detector). A composite task may need less: Task C's solved episodes came to
    # 0.95-0.97, its failed ones 0.93 at most, and the run's reward check then names a threshold between them.
    reward_threshold: float = 0.99
    # the offline frames' reward: "pretraining" keeps the checkpoint's own rule (policy.iql.reward_rule, the
    # released code's choice), "cosine" takes the online one (the paper's wording). Not "cosine" by default: a
    # relabeled offline goal is often a frame of a still stretch of its episode (the expert holds once done):
    # the cosine at 0.95 calls 0.48 of the future-frame goals reached one step after t, where pre-training's
    # next-frame rule counts only the 0.1 of goals that are s_{t+1} (measured on the four-camera checkpoint,
    # results/finetune_diagnosis): Q and V would be retrained to another value.
    offline_reward: str = "pretraining"
    # the planner scores subgoals with the value function as pre-training left it, not with the V fine-tuning
    # retrains: True, as in the released code (its fine-tuning never trains plan_vf): the planner's value
    # range (planner.v_min, v_max) is calibrated to the pre-trained V, and the V fine-tuning retrains on the
    # online reward drifts from it. Held-out drawer-open-v3@corner3, one checkpoint that solves 23 of 50
    # evaluation episodes, 50 online episodes, the same run otherwise: 24 of 50 after fine-tuning with the
    # planner's value frozen, 10 of 50 with the V fine-tuning trains, and 26 of 50 with that run's pi and the
    # pre-trained V put back (results/planning_value).
    freeze_planning_value: bool = True
    lr: float = 3e-4  # Adam's learning rate of Q, V and pi
    # a critic warm-up: until this many online episodes are collected, updates train Q and V only and pi
    # stays the checkpoint's (0: pi trains from the first update, the paper), so pi's AWR first reads the
    # advantages of a Q and V that have taken in the online reward, on a buffer of the checkpoint's own
    # episodes. Held-out drawer-open-v3@corner3 (50 online episodes): 25 keeps a checkpoint that solves 28 of
    # 50 test episodes at 26, where 0 takes it to 0, but takes another's 9 to 0
    # (results/finetune_trust_region)
    actor_warmup_episodes: int = 0
    # the weight of a trust region to the pre-trained pi: pi's loss gains weight * E[KL(pre-trained pi || pi)]
    # on every batch sample (0: none, the paper and the released code). Held-out drawer-open-v3@corner3
    # (configs/reproduce_viewpoints.json, which sets 100; 50 online episodes): 100 keeps three checkpoints'
    # 9, 40 and 28 of 50 test episodes at 8, 40 and 25, where 0 takes the third to 0. A hundred updates of
    # pi's own objective lose a held-out success (results/finetune_trust_region and reproduce_trust_region).
    # 0 here: it holds pi near a checkpoint that may solve little yet (Task C: one fine-tuning seed of three
    # climbs 26 -> 60 without it, results/tasks_abc)
    trust_region: float = 0.0
    # more pre-trained checkpoints to choose from beside --policy.path: --candidates='[CKPT_B,CKPT_C]' (the
    # same --policy.* overrides apply to each). Each candidate runs the first select_episodes exploring
    # episodes of its fine-tuning (<output_dir>/candidates/<k>, the same seeds for all); the one whose reward
    # toward the goal image fired in most of them (ties: the higher mean max_goal_cosine, then the earlier
    # one) fine-tunes on from there, its episodes and updates kept (<output_dir>/selection.json). The run's
    # whole budget is --online_episodes, selection included. Why: a checkpoint's held-out success is a draw
    # of its latent stage (14 to 80 of 100 test episodes over six on drawer-open-v3@corner3), which
    # fine-tuning keeps (results/latent_rerun). There, with two candidates a training seed, FLAP fine-tunes
    # to 66.7 of 100 (three seeds, 50 online episodes in all) against 46.3 without the choice
    # (results/candidate_selection)
    candidates: list[str] = field(default_factory=list)
    select_episodes: int = 10  # exploring episodes per candidate when choosing among --candidates
    seed: int = 1000  # seeds the exploring envs, the batches and the networks' noise
    output_dir: Path = Path("outputs/finetune")  # checkpoints, finetune_log, online_episodes.jsonl, curve
    resume: bool = False  # continue an interrupted run in output_dir from its last checkpoint
    job_name: str = "flap_finetune"  # the run's name (WandB)
    # LeRobot's WandB settings (--wandb.enable=true: evaluations and update losses are logged)
    wandb: WandBConfig = field(default_factory=WandBConfig)

    # what LeRobot's WandBLogger reads of a training config
    is_reward_model_training = False

    def to_dict(self) -> dict:
        return draccus.encode(self)

    def __post_init__(self):
        policy_path = parser.get_path_arg("policy")
        if policy_path:
            check_flap_checkpoint(policy_path, "lerobot-flap-finetune")  # before FLAP-only overrides can fail
            overrides = parser.get_cli_overrides("policy") or []
            self.policy = PreTrainedConfig.from_pretrained(policy_path, cli_overrides=overrides)
            self.policy.pretrained_path = Path(policy_path)

    def candidate_policy(self, k: int) -> PreTrainedConfig:
        """Candidate ``k``'s config: 0 is ``--policy.path``'s, k >= 1 ``--candidates``' (k - 1)-th, with the
        command's ``--policy.*`` overrides."""
        if k == 0:
            return self.policy
        path = self.candidates[k - 1]
        check_flap_checkpoint(path, "lerobot-flap-finetune", "candidates")
        overrides = parser.get_cli_overrides("policy") or []
        policy = PreTrainedConfig.from_pretrained(path, cli_overrides=overrides)
        policy.pretrained_path = Path(path)
        return policy

    @property
    def push(self) -> bool:
        """Push at the end when ``--policy.repo_id`` is given, unless ``--policy.push_to_hub=false`` is too
        (the checkpoint's own stored ``push_to_hub`` describes its pre-training run, not this one)."""
        overrides = [o.lower() for o in parser.get_cli_overrides("policy") or []]
        return bool(self.policy.repo_id) and not any(
            o.lstrip("-") in ("push_to_hub=false", "push_to_hub=0") for o in overrides
        )

    @classmethod
    def __get_path_fields__(cls) -> list[str]:
        return ["policy"]

    def validate(self) -> None:
        """Check every field before any work (a UsageError naming the flag)."""
        check(
            self.policy is not None,
            "policy.path",
            None,
            "required: the pre-trained FLAP checkpoint (folder or hub id)",
        )
        check(
            self.dataset.root is not None,
            "dataset.root",
            None,
            "required: the offline data mixed into fine-tuning batches (the pre-training dataset)",
        )
        check_dataset_root(self.dataset.root)
        check(self.n_envs >= 1, "n_envs", self.n_envs, "must be >= 1")
        for name in ("online_episodes", "eval_every"):
            value = getattr(self, name)
            check(
                value >= self.n_envs and value % self.n_envs == 0,
                name,
                value,
                f"must be a positive multiple of --n_envs={self.n_envs} (episodes run n_envs at a time)",
            )
        for name in ("eval_episodes", "batch_size", "save_every"):
            check(getattr(self, name) >= 1, name, getattr(self, name), "must be >= 1")
        check(self.updates_per_step > 0, "updates_per_step", self.updates_per_step, "must be > 0")
        check(self.lr > 0, "lr", self.lr, "must be > 0 (paper: 3e-4)")
        check(self.trust_region >= 0, "trust_region", self.trust_region, "must be >= 0 (0: none)")
        check(
            0 <= self.actor_warmup_episodes <= self.online_episodes,
            "actor_warmup_episodes",
            self.actor_warmup_episodes,
            f"must be in [0, --online_episodes={self.online_episodes}] (0: pi trains from the first update)",
        )
        check(
            self.explore_std_scale >= 0,
            "explore_std_scale",
            self.explore_std_scale,
            "must be >= 0 (1: sample pi, 0: its mean)",
        )
        check(
            0.0 <= self.fraction_planning <= 1.0,
            "fraction_planning",
            self.fraction_planning,
            "must be in [0, 1] (1: every exploring episode follows planned subgoals)",
        )
        check(
            0.0 <= self.offline_fraction <= 1.0,
            "offline_fraction",
            self.offline_fraction,
            "must be in [0, 1]",
        )
        check(
            self.goal_next_fraction >= 0
            and self.goal_future_fraction >= 0
            and self.goal_next_fraction + self.goal_future_fraction <= 1.0,
            "goal_next_fraction",
            self.goal_next_fraction,
            f"and --goal_future_fraction={self.goal_future_fraction} must be >= 0 and sum "
            "to at most 1 (the rest is the commanded goals)",
        )
        if getattr(self.env, "terminate_on_success", False) is None:
            self.env.terminate_on_success = False  # unset: run on (why: reward_threshold's comment)
        check(
            -1.0 <= self.reward_threshold <= 1.0,
            "reward_threshold",
            self.reward_threshold,
            "is a cosine similarity: must be in [-1, 1] (default 0.99; released code: 0.95)",
        )
        check(
            self.offline_reward in ("pretraining", "cosine"),
            "offline_reward",
            self.offline_reward,
            "use pretraining (the checkpoint's own rule on offline frames) or cosine (the online reward)",
        )
        self.check_policy(self.policy)
        if self.candidates:
            self.check_selection()
        selected = (self.output_dir / "candidates").exists()  # a run that chose among --candidates
        has_run = selected or (self.output_dir / "checkpoints" / "last").exists()
        if self.resume:
            check(
                has_run,
                "resume",
                "true",
                f"there is no earlier run in --output_dir={self.output_dir} to resume; "
                "drop --resume to start one",
            )
            saved = self.output_dir / SELECTION_FILE
            earlier = json.loads(saved.read_text())["plan"] if saved.exists() else {"candidates": []}
            check_same_plan(
                earlier, self.selection_plan(), f"the run in {self.output_dir}", "pick a new --output_dir"
            )
        else:
            check(
                not selected and not (self.output_dir / "checkpoints").exists(),
                "output_dir",
                self.output_dir,
                "holds checkpoints of an earlier run; pass --resume=true to continue it, or pick a new "
                "--output_dir",
            )

    def selection_plan(self) -> dict:
        """What a resumed run must share with the choice among ``--candidates`` it continues."""
        if not self.candidates:
            return {"candidates": []}
        return {
            "policy.path": str(self.policy.pretrained_path),
            "candidates": list(self.candidates),
            "select_episodes": self.select_episodes,
        }

    def check_policy(self, policy: PreTrainedConfig) -> None:
        """What a checkpoint's own config must allow of this run."""
        check(
            self.fraction_planning == 1.0 or policy.use_planner,
            "fraction_planning",
            self.fraction_planning,
            "but the policy explores without the planner (--policy.use_planner=false), so no episode plans; "
            "drop the flag or pass --policy.use_planner=true",
        )
        check(
            self.freeze_planning_value or not policy.planner.separate_value,
            "freeze_planning_value",
            "false",
            "but the checkpoint plans with a separate planning value (planner.separate_value of "
            f"{policy.pretrained_path}), which fine-tuning does not train; drop the flag",
        )

    def check_selection(self) -> None:
        """``--candidates``: a budget that holds every candidate's first episodes (each candidate's own config
        is checked as it loads, ``selection.Selection``)."""
        check(
            self.select_episodes >= self.n_envs and self.select_episodes % self.n_envs == 0,
            "select_episodes",
            self.select_episodes,
            f"must be a positive multiple of --n_envs={self.n_envs} (episodes run n_envs at a time)",
        )
        n = len(self.candidates) + 1
        check(
            self.online_episodes >= n * self.select_episodes,
            "online_episodes",
            self.online_episodes,
            f"is the whole run's budget: it must hold the first --select_episodes={self.select_episodes} "
            f"exploring episodes of each of the {n} candidates ({n * self.select_episodes})",
        )

    @property
    def mixing(self) -> Mixing:
        return Mixing(
            batch_size=self.batch_size,
            offline_fraction=self.offline_fraction,
            next_fraction=self.goal_next_fraction,
            future_fraction=self.goal_future_fraction,
        )

    def plan(self) -> dict:
        """What a resumed run must share with the run it continues (``online_episodes`` may grow)."""
        return json.loads(
            json.dumps(
                {
                    "policy.path": str(self.policy.pretrained_path),
                    "policy.iql.awr_beta": self.policy.iql.awr_beta,
                    "env": draccus.encode(self.env),
                    "dataset": draccus.encode(self.dataset),
                    "n_envs": self.n_envs,
                    "seed": self.seed,
                    "eval_every": self.eval_every,
                    "eval_episodes": self.eval_episodes,
                    "eval_use_planner": self.eval_use_planner,
                    "batch_size": self.batch_size,
                    "updates_per_step": self.updates_per_step,
                    "offline_fraction": self.offline_fraction,
                    "goal_next_fraction": self.goal_next_fraction,
                    "goal_future_fraction": self.goal_future_fraction,
                    "reward_threshold": self.reward_threshold,
                    "offline_reward": self.offline_reward,
                    "explore_std_scale": self.explore_std_scale,
                    "fraction_planning": self.fraction_planning,
                    "freeze_planning_value": self.freeze_planning_value,
                    "lr": self.lr,
                    "actor_warmup_episodes": self.actor_warmup_episodes,
                    "trust_region": self.trust_region,
                },
                default=str,
            )
        )


def check_compatible(policy_cfg: PreTrainedConfig, env_cfg: EnvConfig, meta: LeRobotDatasetMetadata) -> None:
    """The env and the dataset (its ``meta``) must match the checkpoint, before any episode runs."""
    env_action = tuple(env_cfg.features["action"].shape)
    ckpt_action = tuple(policy_cfg.action_feature.shape)
    check(
        env_action == ckpt_action,
        "env.type",
        env_cfg.type,
        f"acts with shape {env_action} but the checkpoint with {ckpt_action}; fine-tune on the checkpoint's "
        "env",
    )
    env_image = env_cfg.features.get("pixels/image")
    ckpt_image = policy_cfg.input_features[policy_cfg.image_key].shape
    if env_image is not None:
        check(
            tuple(env_image.shape[:2]) == tuple(ckpt_image[1:]),
            "env.image_size",
            env_image.shape[0],
            f"but the checkpoint was trained on {tuple(ckpt_image[1:])} images: set "
            f"--env.image_size={ckpt_image[1]}",
        )
    feats = meta.features
    check(
        policy_cfg.image_key in feats,
        "dataset.root",
        meta.root,
        f"lacks the checkpoint's camera {policy_cfg.image_key!r} (it has {meta.camera_keys}); "
        "pass the pre-training dataset",
    )
    check(
        tuple(feats["action"]["shape"]) == ckpt_action,
        "dataset.root",
        meta.root,
        f"holds actions of shape {tuple(feats['action']['shape'])}, the checkpoint {ckpt_action}; "
        "pass the pre-training dataset",
    )


def check_resume_plan(saved: dict | None, cfg: FinetuneConfig) -> None:
    """Refuse to resume with a command whose plan differs from the interrupted run's (older runs:
    unchecked)."""
    if saved is None:
        return
    # runs saved before these flags existed explored with pi's std, planned with the V they trained, and
    # trained pi from the first update with no trust region
    saved = {
        "explore_std_scale": 1.0,
        "freeze_planning_value": False,
        "actor_warmup_episodes": 0,
        "trust_region": 0.0,
        "eval_use_planner": None,
        "fraction_planning": 1.0,
        **saved,
    }
    now = cfg.plan()
    if "policy.iql.awr_beta" not in saved:  # runs saved before fine-tuning had its own AWR beta: unchecked
        now.pop("policy.iql.awr_beta")
    check_same_plan(saved, now, f"the run in {cfg.output_dir}", "pick a new --output_dir")
