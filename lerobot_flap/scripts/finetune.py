"""``lerobot-flap-finetune``: online fine-tuning of a pre-trained FLAP checkpoint with planned subgoals.

    lerobot-flap-finetune --policy.path=CKPT --dataset.repo_id=local/mw_broad --dataset.root=DIR \
        --env.type=flap_metaworld --env.task=drawer-open-v3 --env.camera=corner3 \
        --online_episodes=200 --eval_every=10 --batch_size=256 --output_dir=outputs/ft_drawer \
        --policy.push_to_hub=false
    lerobot-flap-finetune ... --resume=true      # continues an interrupted run where it stopped

Checkpoints: ``<output_dir>/checkpoints/<episodes>/{pretrained_model, training_state}`` and ``last``, in
LeRobot's layout (``lerobot-eval --policy.path=<output_dir>/checkpoints/last/pretrained_model``); the
replay buffer and the random generators are saved with the training state, so a resumed run ends where an
uninterrupted one would have. Logs: ``finetune_log.csv``/``.json`` and ``success_curve.png``.
"""

import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import draccus
import torch
from lerobot.common.train_utils import save_training_state, update_last_checkpoint
from lerobot.common.wandb_utils import WandBLogger
from lerobot.configs import parser
from lerobot.configs.default import WandBConfig
from lerobot.configs.policies import PreTrainedConfig
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.envs import EnvConfig
from lerobot.policies.factory import make_policy, make_pre_post_processors
from lerobot.processor import NormalizerProcessorStep, TransitionKey, create_transition
from lerobot.utils.constants import OBS_STATE
from lerobot.utils.random_utils import load_rng_state, set_seed
from safetensors.torch import load_file
from tqdm import tqdm

from ..envs.configs import FLAPMetaWorldEnvConfig
from ..errors import check, check_checkpoint_path, check_dataset_root, check_same_plan, entrypoint
from ..online.finetune import FineTuner, Mixing, min_max_normalize, write_log

STATE_FILE = "flap_finetune.pt"


@dataclass
class DatasetArg:
    repo_id: str = "local/mw_broad"
    root: str | None = None
    episodes: list[int] | None = None  # the offline episodes to mix in (default: all)


@dataclass
class FinetuneConfig:
    """Args:
    policy.path: the pre-trained FLAP checkpoint (folder or hub id); ``--policy.<field>`` overrides.
    dataset: the offline data mixed into every batch (the pre-training dataset).
    env: the target task (``--env.type=flap_metaworld --env.task=... --env.camera=...``).
    online_episodes: episodes of online interaction. n_envs: envs collecting in parallel (vectorized).
    eval_every: online episodes between evaluations. eval_episodes: seeded evaluation episodes.
    batch_size: gradient batch (paper: 128; released code: 256). updates_per_step: gradient steps per env step.
    offline_fraction: share of a batch from the offline dataset (paper: 0.6; released code: 0.4).
    goal_next_fraction, goal_future_fraction: online goals s_{t+1} / a future frame; the rest (default 0.3)
        is the commanded (sub)goal (paper: 30% ground truth, 70% relabeled).
    reward_threshold: eps of the reward r = 0 if cos(mu_{s'}, z_g) >= eps else -1 (released code: 0.95).
    lr: Adam learning rate of Q, V and pi. save_every: episodes between checkpoints.
    wandb: LeRobot's WandB settings (``--wandb.enable=true``): evaluations and update losses are logged.
    """

    policy: PreTrainedConfig | None = None
    dataset: DatasetArg = field(default_factory=DatasetArg)
    env: EnvConfig = field(default_factory=FLAPMetaWorldEnvConfig)
    output_dir: Path = Path("outputs/finetune")
    online_episodes: int = 200
    n_envs: int = 5
    use_async_envs: bool = False
    eval_every: int = 10
    eval_episodes: int = 10
    batch_size: int = 256
    updates_per_step: float = 1.0
    offline_fraction: float = 0.6
    goal_next_fraction: float = 0.1
    goal_future_fraction: float = 0.6
    reward_threshold: float = 0.95
    lr: float = 3e-4
    save_every: int = 50
    seed: int = 1000
    resume: bool = False
    job_name: str = "flap_finetune"
    wandb: WandBConfig = field(default_factory=WandBConfig)

    # what LeRobot's WandBLogger reads of a training config
    is_reward_model_training = False

    def to_dict(self) -> dict:
        return draccus.encode(self)

    def __post_init__(self):
        policy_path = parser.get_path_arg("policy")
        if policy_path:
            check_checkpoint_path(policy_path)
            kind = PreTrainedConfig.from_pretrained(policy_path).type  # before FLAP-only overrides can fail
            check(kind == "flap", "policy.path", policy_path, f"holds a {kind!r} policy; lerobot-flap-finetune needs FLAP")
            overrides = parser.get_cli_overrides("policy") or []
            self.policy = PreTrainedConfig.from_pretrained(policy_path, cli_overrides=overrides)
            self.policy.pretrained_path = Path(policy_path)

    @property
    def push(self) -> bool:
        """Push at the end when ``--policy.repo_id`` is given, unless ``--policy.push_to_hub=false`` is too
        (the checkpoint's own stored ``push_to_hub`` describes its pre-training run, not this one)."""
        overrides = [o.lower() for o in parser.get_cli_overrides("policy") or []]
        return bool(self.policy.repo_id) and not any(o.lstrip("-") in ("push_to_hub=false", "push_to_hub=0")
                                                     for o in overrides)

    @classmethod
    def __get_path_fields__(cls) -> list[str]:
        return ["policy"]

    def validate(self) -> None:
        """Check every field before any work (a UsageError naming the flag)."""
        check(self.policy is not None, "policy.path", None, "required: the pre-trained FLAP checkpoint (folder or hub id)")
        check(self.policy.type == "flap", "policy.path", self.policy.pretrained_path,
              f"holds a {self.policy.type!r} policy; lerobot-flap-finetune needs FLAP")
        check(self.dataset.root is not None, "dataset.root", None,
              "required: the offline data mixed into fine-tuning batches (the pre-training dataset)")
        check_dataset_root(self.dataset.root)
        check(self.n_envs >= 1, "n_envs", self.n_envs, "must be >= 1")
        for name in ("online_episodes", "eval_every"):
            value = getattr(self, name)
            check(value >= self.n_envs and value % self.n_envs == 0, name, value,
                  f"must be a positive multiple of --n_envs={self.n_envs} (episodes run n_envs at a time)")
        for name in ("eval_episodes", "batch_size", "save_every"):
            check(getattr(self, name) >= 1, name, getattr(self, name), "must be >= 1")
        check(self.updates_per_step > 0, "updates_per_step", self.updates_per_step, "must be > 0")
        check(self.lr > 0, "lr", self.lr, "must be > 0 (paper: 3e-4)")
        check(0.0 <= self.offline_fraction <= 1.0, "offline_fraction", self.offline_fraction, "must be in [0, 1]")
        check(self.goal_next_fraction >= 0 and self.goal_future_fraction >= 0
              and self.goal_next_fraction + self.goal_future_fraction <= 1.0, "goal_next_fraction",
              self.goal_next_fraction, f"and --goal_future_fraction={self.goal_future_fraction} must be >= 0 and sum "
              "to at most 1 (the rest is the commanded goals)")
        check(-1.0 <= self.reward_threshold <= 1.0, "reward_threshold", self.reward_threshold,
              "is a cosine similarity: must be in [-1, 1] (released code: 0.95)")
        has_run = (self.output_dir / "checkpoints" / "last").exists()
        if self.resume:
            check(has_run, "resume", "true", f"there is no earlier run in --output_dir={self.output_dir} to resume; "
                  "drop --resume to start one")
        else:
            check(not (self.output_dir / "checkpoints").exists(), "output_dir", self.output_dir,
                  "holds checkpoints of an earlier run; pass --resume=true to continue it, or pick a new --output_dir")

    def plan(self) -> dict:
        """What a resumed run must share with the run it continues (``online_episodes`` may grow)."""
        return json.loads(json.dumps({
            "policy.path": str(self.policy.pretrained_path), "env": draccus.encode(self.env),
            "dataset": draccus.encode(self.dataset), "n_envs": self.n_envs, "seed": self.seed,
            "eval_every": self.eval_every, "eval_episodes": self.eval_episodes, "batch_size": self.batch_size,
            "updates_per_step": self.updates_per_step, "offline_fraction": self.offline_fraction,
            "goal_next_fraction": self.goal_next_fraction, "goal_future_fraction": self.goal_future_fraction,
            "reward_threshold": self.reward_threshold, "lr": self.lr,
        }, default=str))


def check_resume_plan(saved: dict | None, cfg: FinetuneConfig) -> None:
    """Refuse to resume with a command whose plan differs from the interrupted run's (older runs: unchecked)."""
    if saved is None:
        return
    check_same_plan(saved, cfg.plan(), f"the run in {cfg.output_dir}", "pick a new --output_dir")


def check_compatible(policy_cfg, env_cfg, dataset: LeRobotDataset) -> None:
    """The env and the dataset must match the checkpoint, before any episode runs."""
    env_action = tuple(env_cfg.features["action"].shape)
    ckpt_action = tuple(policy_cfg.action_feature.shape)
    check(env_action == ckpt_action, "env.type", env_cfg.type,
          f"acts with shape {env_action} but the checkpoint with {ckpt_action}; fine-tune on the checkpoint's env")
    env_image = env_cfg.features.get("pixels/image")
    ckpt_image = policy_cfg.input_features[policy_cfg.image_key].shape
    if env_image is not None:
        check(tuple(env_image.shape[:2]) == tuple(ckpt_image[1:]), "env.image_size", env_image.shape[0],
              f"but the checkpoint was trained on {tuple(ckpt_image[1:])} images: set --env.image_size={ckpt_image[1]}")
    feats = dataset.meta.features
    check(policy_cfg.image_key in feats, "dataset.root", dataset.root,
          f"lacks the checkpoint's camera {policy_cfg.image_key!r} (it has {dataset.meta.camera_keys}); "
          "pass the pre-training dataset")
    check(tuple(feats["action"]["shape"]) == ckpt_action, "dataset.root", dataset.root,
          f"holds actions of shape {tuple(feats['action']['shape'])}, the checkpoint {ckpt_action}; "
          "pass the pre-training dataset")


def _offline_states(dataset: LeRobotDataset, normalizer: NormalizerProcessorStep) -> torch.Tensor:
    """(N, S) every offline frame's state, standardized exactly as the checkpoint's preprocessor does it."""
    states = torch.as_tensor(dataset.hf_dataset.data.table.column(OBS_STATE).to_pylist(), dtype=torch.float32)
    return normalizer(create_transition(observation={OBS_STATE: states}))[TransitionKey.OBSERVATION][OBS_STATE]


def _offline_transitions(dataset: LeRobotDataset, episodes: list[int] | None, stats: dict):
    table = dataset.hf_dataset.data.table
    actions = torch.as_tensor(table.column("action").to_pylist(), dtype=torch.float32)
    episode_index = torch.as_tensor(table.column("episode_index").to_numpy())
    keep = torch.ones(len(actions), dtype=torch.bool) if episodes is None else torch.isin(episode_index, torch.tensor(episodes))
    eps = dataset.meta.episodes
    last = torch.zeros(len(actions), dtype=torch.bool)
    last[torch.as_tensor(eps["dataset_to_index"]) - 1] = True
    return min_max_normalize(actions, stats), keep & ~last


def _save(out: Path, tuner: FineTuner, pre, post, episodes_done: int, log: list[dict], counters: dict, cfg) -> None:
    ckpt = out / "checkpoints" / f"{episodes_done:06d}"
    tuner.policy.save_pretrained(ckpt / "pretrained_model")
    pre.save_pretrained(ckpt / "pretrained_model")
    post.save_pretrained(ckpt / "pretrained_model")
    (ckpt / "pretrained_model" / "finetune_config.json").write_text(json.dumps(draccus.encode(cfg), indent=1, default=str))
    save_training_state(ckpt, episodes_done, tuner.optimizer)
    torch.save({"tuner": tuner.state_dict(), "log": log, "counters": counters, "plan": cfg.plan()},
               ckpt / "training_state" / STATE_FILE)
    update_last_checkpoint(ckpt)


def finetune(cfg: FinetuneConfig) -> Path:
    cfg.validate()
    set_seed(cfg.seed)
    out = Path(cfg.output_dir)
    dataset = LeRobotDataset(cfg.dataset.repo_id, root=cfg.dataset.root)
    check_compatible(cfg.policy, cfg.env, dataset)
    policy = make_policy(cfg.policy, ds_meta=dataset.meta)
    ckpt_path = str(cfg.policy.pretrained_path)
    pre, post = make_pre_post_processors(cfg.policy, pretrained_path=ckpt_path)
    normalizer = next(s for s in pre.steps if isinstance(s, NormalizerProcessorStep))  # the checkpoint's stats
    offline_actions, offline_mask = _offline_transitions(dataset, cfg.dataset.episodes, normalizer.stats)
    mixing = Mixing(cfg.batch_size, cfg.offline_fraction, cfg.goal_next_fraction, cfg.goal_future_fraction,
                    cfg.reward_threshold)
    offline_states = _offline_states(dataset, normalizer) if cfg.policy.use_state else None
    tuner = FineTuner(policy, offline_actions, offline_mask, mixing, cfg.lr, cfg.seed, offline_states)

    log: list[dict] = []
    counters = {"episodes": 0, "env_steps": 0, "grad_steps": 0, "wall_s": 0.0, "env_s": 0.0, "policy_s": 0.0,
                "update_s": 0.0, "eval_s": 0.0}
    last = out / "checkpoints" / "last"
    if cfg.resume:
        state = torch.load(last / "training_state" / STATE_FILE, weights_only=False)
        check_resume_plan(state.get("plan"), cfg)
        policy.load_state_dict(load_file(str(last / "pretrained_model" / "model.safetensors")))
        tuner.load_state_dict(state["tuner"])
        log, counters = state["log"], state["counters"]
        load_rng_state(last / "training_state")
        logging.info(f"resumed at {counters['episodes']} online episodes from {last}")
    out.mkdir(parents=True, exist_ok=True)

    envs = cfg.env.create_envs(n_envs=cfg.n_envs, use_async_envs=cfg.use_async_envs)
    vec = next(iter(next(iter(envs.values())).values()))
    eval_seeds = [cfg.seed + 10**6 + i for i in range(cfg.eval_episodes)]

    def evaluate() -> float:
        t0 = time.perf_counter()
        wins = []
        for start in range(0, len(eval_seeds), cfg.n_envs):
            # every env runs an episode; those past the last seed repeat earlier ones and are not counted
            seeds = [eval_seeds[(start + j) % len(eval_seeds)] for j in range(cfg.n_envs)]
            ok, _, _ = tuner.run_episodes(vec, pre, post, seeds, explore=False, record=False)
            wins += ok[: len(eval_seeds) - start]
        counters["eval_s"] += time.perf_counter() - t0
        return sum(wins) / len(wins)

    if not log:
        log.append({"online_episodes": 0, "env_steps": 0, "grad_steps": 0, "success_rate": evaluate()})
        write_log(log, out)
    wandb = WandBLogger(cfg) if cfg.wandb.enable else None
    bar = tqdm(total=cfg.online_episodes, initial=counters["episodes"], desc="Fine-tuning", unit="episode")
    start = time.perf_counter() - counters["wall_s"]
    try:
        while counters["episodes"] < cfg.online_episodes:
            seeds = [cfg.seed + counters["episodes"] + e for e in range(cfg.n_envs)]
            _, steps, timing = tuner.run_episodes(vec, pre, post, seeds, explore=True, record=True)
            counters["env_s"] += timing["env_s"]
            counters["policy_s"] += timing["policy_s"]
            t0 = time.perf_counter()
            for _ in range(max(1, round(steps * cfg.updates_per_step))):
                info = tuner.update()
                counters["grad_steps"] += 1
            counters["update_s"] += time.perf_counter() - t0
            counters["episodes"] += cfg.n_envs
            counters["env_steps"] += steps
            counters["wall_s"] = time.perf_counter() - start
            if wandb:
                wandb.log_dict(info | {"env_steps": counters["env_steps"]}, step=counters["episodes"])
            if counters["episodes"] % cfg.eval_every == 0:
                log.append({"online_episodes": counters["episodes"], "env_steps": counters["env_steps"],
                            "grad_steps": counters["grad_steps"], "success_rate": evaluate()})
                write_log(log, out)
                if wandb:
                    wandb.log_dict(log[-1], step=counters["episodes"], mode="eval")
            if counters["episodes"] % cfg.save_every == 0 or counters["episodes"] == cfg.online_episodes:
                _save(out, tuner, pre, post, counters["episodes"], log, counters, cfg)
            bar.update(cfg.n_envs)
            bar.set_postfix(env_steps_s=f"{counters['env_steps'] / max(counters['env_s'] + counters['policy_s'], 1e-9):.0f}",
                            success=f"{log[-1]['success_rate']:.0%}")
    finally:
        bar.close()
        vec.close()
    wall = counters["wall_s"]
    print(f"fine-tuned for {counters['episodes']} episodes ({counters['env_steps']} env steps, "
          f"{counters['grad_steps']} gradient steps) in {wall:.0f} s; final success rate {log[-1]['success_rate']:.0%}")
    print(json.dumps({k: round(v, 2) if isinstance(v, float) else v for k, v in counters.items()}))
    if cfg.push:
        policy.push_to_hub(cfg.policy.repo_id)
        pre.push_to_hub(cfg.policy.repo_id)
        post.push_to_hub(cfg.policy.repo_id)
    return out


@entrypoint(resume_hint="the last checkpoint is kept; continue with the same command and --resume=true.")
def main(cfg: FinetuneConfig):
    logging.basicConfig(level=logging.INFO)
    finetune(cfg)


if __name__ == "__main__":
    main()
