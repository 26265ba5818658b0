"""The online fine-tuning loop (``lerobot-flap-finetune``): collect with planned subgoals, update Q, V and pi.

Checkpoints: ``<output_dir>/checkpoints/<episodes>/{pretrained_model, training_state}`` and ``last``, in
LeRobot's layout (``lerobot-eval --policy.path=<output_dir>/checkpoints/last/pretrained_model``); the replay
buffer and the random generators are saved with the training state, so a resumed run ends where an
uninterrupted one would have. Logs: ``finetune_log.csv``/``.json`` and ``success_curve.png``; a row per
evaluation holds the online episodes, env and gradient steps so far, ``online_successes`` (how many of the
exploring episodes the env counted as solved: 0 means the online data has yet to show the task done), the
success rate on the fixed evaluation seeds (``eval_planner``: whether they pursued planned subgoals, as
``--eval_use_planner`` says), and the means of the update statistics over the gradient steps since the row
before (``reward/reached``, ``actor/weight_clipped``, ``actor/goal_sensitivity``, ``value/v_mean``, ...: the
keys of ``latent_update.iql_terms``' info), so a run whose actor drifts or whose reward fires on every sample
is seen in the log. ``online_episodes.jsonl``: a record per exploring episode (``FineTuner.online_episodes``);
each row's ``reward/fired_solved`` and ``reward/fired_failed`` say whether the reward toward the goal tells
the solved episodes from the failed ones (``plots.reward_check``). With ``--candidates``,
``<output_dir>/candidates/<k>`` holds each candidate's first episodes and ``selection.json`` the pick
(:mod:`.selection`); the rest of the run, in ``<output_dir>``, is the winner's.
"""

import json
import logging
import time
from pathlib import Path

import draccus
import torch
from lerobot.common.train_utils import save_training_state, update_last_checkpoint
from lerobot.common.wandb_utils import WandBLogger
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.policies.factory import make_policy, make_pre_post_processors
from lerobot.processor import NormalizerProcessorStep, PolicyProcessorPipeline
from lerobot.utils.random_utils import load_rng_state, set_seed
from safetensors.torch import load_file
from tqdm import tqdm

from .config import FinetuneConfig, check_compatible, check_resume_plan
from .plots import reward_check, reward_counts, reward_warning, write_episodes, write_log
from .selection import Selection
from .tuner import FineTuner, OfflineTransitions

STATE_FILE = "flap_finetune.pt"


class UpdateMeans:
    """Each statistic's mean over the gradient steps that logged it since the last log row; saved with the
    training state (``state_dict``), so a resumed run's rows equal an uninterrupted run's."""

    def __init__(self, state: dict | None = None):
        state = state or {"sums": {}, "counts": {}}
        self.sums: dict[str, float] = dict(state["sums"])
        self.counts: dict[str, int] = dict(state["counts"])

    def add(self, info: dict) -> None:
        for key, value in info.items():
            self.sums[key] = self.sums.get(key, 0.0) + value
            self.counts[key] = self.counts.get(key, 0) + 1

    def pop(self) -> dict[str, float]:
        """The means so far (none before the first step; 4 significant digits), and a fresh window."""
        means = {key: float(f"{total / self.counts[key]:.4g}") for key, total in self.sums.items()}
        self.sums, self.counts = {}, {}
        return means

    def state_dict(self) -> dict:
        return {"sums": dict(self.sums), "counts": dict(self.counts)}


def save_checkpoint(
    out: Path,
    tuner: FineTuner,
    pre,
    post,
    episodes_done: int,
    log: list[dict],
    counters: dict,
    update_means: UpdateMeans,
    cfg: FinetuneConfig,
) -> None:
    """``<out>/checkpoints/<episodes>``: the policy and processors, and the training state a resume needs."""
    ckpt = out / "checkpoints" / f"{episodes_done:06d}"
    tuner.policy.save_pretrained(ckpt / "pretrained_model")
    pre.save_pretrained(ckpt / "pretrained_model")
    post.save_pretrained(ckpt / "pretrained_model")
    (ckpt / "pretrained_model" / "finetune_config.json").write_text(
        json.dumps(draccus.encode(cfg), indent=1, default=str)
    )
    save_training_state(ckpt, episodes_done, tuner.optimizer)
    torch.save(
        {
            "tuner": tuner.state_dict(),
            "log": log,
            "counters": counters,
            "update_means": update_means.state_dict(),
            "plan": cfg.plan(),
        },
        ckpt / "training_state" / STATE_FILE,
    )
    update_last_checkpoint(ckpt)


def report_reward_check(episodes: list[dict], out: Path) -> None:
    """How often the reward toward the goal fired in solved and in failed exploring episodes, and a warning
    when it cannot tell them apart (``plots.reward_warning``)."""
    counts = reward_counts(episodes)
    (fired_solved, solved), (fired_failed, failed) = counts["solved"], counts["failed"]
    if not solved or not failed:
        return
    print(
        f"the reward toward the goal fired in {fired_solved} of {solved} solved exploring episodes and in "
        f"{fired_failed} of {failed} failed ones ({out / 'online_episodes.jsonl'})"
    )
    if warning := reward_warning(episodes):
        logging.warning(warning)


def make_tuner(cfg: FinetuneConfig) -> tuple[FineTuner, PolicyProcessorPipeline, PolicyProcessorPipeline]:
    """The run's ``FineTuner`` (the checkpoint, its offline data, the optimizer) and the checkpoint's pre- and
    postprocessor, after checking that the env and dataset match the checkpoint; ``cfg`` is validated."""
    dataset = LeRobotDataset(cfg.dataset.repo_id, root=cfg.dataset.root)
    check_compatible(cfg.policy, cfg.env, dataset.meta)
    policy = make_policy(cfg.policy, ds_meta=dataset.meta)
    if cfg.freeze_planning_value:
        policy.freeze_planning_value()  # before a resume loads the run's weights, planning value included
    pre, post = make_pre_post_processors(cfg.policy, pretrained_path=str(cfg.policy.pretrained_path))
    normalizer = next(
        s for s in pre.steps if isinstance(s, NormalizerProcessorStep)
    )  # the checkpoint's stats
    offline = OfflineTransitions.from_dataset(
        dataset, normalizer, episodes=cfg.dataset.episodes, use_state=cfg.policy.use_state
    )
    tuner = FineTuner(
        policy,
        offline,
        mixing=cfg.mixing,
        reward_threshold=cfg.reward_threshold,
        offline_reward=cfg.offline_reward,
        explore_std_scale=cfg.explore_std_scale,
        fraction_planning=cfg.fraction_planning,
        trust_region=cfg.trust_region,
        lr=cfg.lr,
        seed=cfg.seed,
    )
    return tuner, pre, post


def finetune(cfg: FinetuneConfig) -> Path:
    """The whole run (or the rest of an interrupted one), the choice among ``--candidates`` included; pushes
    the fine-tuned policy when asked; returns the output folder."""
    cfg.validate()
    if cfg.candidates:
        selection = Selection(cfg)
        for run in selection.pending():
            train(run)
        cfg = selection.winner()
    tuner, pre, post = train(cfg)
    if cfg.push:
        tuner.policy.push_to_hub(cfg.policy.repo_id)
        pre.push_to_hub(cfg.policy.repo_id)
        post.push_to_hub(cfg.policy.repo_id)
    return Path(cfg.output_dir)


def train(cfg: FinetuneConfig) -> tuple[FineTuner, PolicyProcessorPipeline, PolicyProcessorPipeline]:
    """One fine-tuning run of a validated ``cfg`` (or the rest of an interrupted one): its tuner and the
    checkpoint's processors."""
    set_seed(cfg.seed)
    out = Path(cfg.output_dir)
    tuner, pre, post = make_tuner(cfg)
    policy = tuner.policy

    log: list[dict] = []
    counters = {
        "episodes": 0,
        "env_steps": 0,
        "grad_steps": 0,
        "wall_s": 0.0,
        "env_s": 0.0,
        "policy_s": 0.0,
        "update_s": 0.0,
        "eval_s": 0.0,
        "online_successes": 0,  # exploring episodes the env counted as solved
    }
    update_means = UpdateMeans()
    last = out / "checkpoints" / "last"
    if cfg.resume:
        state = torch.load(last / "training_state" / STATE_FILE, weights_only=False)
        check_resume_plan(state.get("plan"), cfg)
        policy.load_state_dict(load_file(str(last / "pretrained_model" / "model.safetensors")))
        tuner.load_state_dict(state["tuner"])
        log, counters = state["log"], counters | state["counters"]  # runs saved before a counter existed
        update_means = UpdateMeans(state.get("update_means"))
        load_rng_state(last / "training_state")
        logging.info(f"resumed at {counters['episodes']} online episodes from {last}")
    out.mkdir(parents=True, exist_ok=True)

    envs = cfg.env.create_envs(n_envs=cfg.n_envs, use_async_envs=cfg.use_async_envs)
    vec = next(iter(next(iter(envs.values())).values()))
    eval_seeds = [cfg.seed + 10**6 + i for i in range(cfg.eval_episodes)]
    eval_planner = policy.config.use_planner if cfg.eval_use_planner is None else cfg.eval_use_planner

    def evaluate() -> dict:
        """The success rate on the fixed evaluation seeds, pi's mean action, with the planner as
        ``--eval_use_planner`` says (unset: as it explores), and ``eval_planner``: whether those episodes
        pursued planned subgoals."""
        t0 = time.perf_counter()
        episodes = []
        explores_with, policy.config.use_planner = policy.config.use_planner, eval_planner
        try:
            for start in range(0, len(eval_seeds), cfg.n_envs):
                # every env runs an episode; those past the last seed repeat earlier ones and are not counted
                seeds = [eval_seeds[(start + j) % len(eval_seeds)] for j in range(cfg.n_envs)]
                ran, _ = tuner.run_episodes(vec, pre, post, seeds, explore=False, record=False)
                episodes += ran[: len(eval_seeds) - start]
        finally:
            policy.config.use_planner = explores_with
        counters["eval_s"] += time.perf_counter() - t0
        return {
            "success_rate": sum(e["success"] for e in episodes) / len(episodes),
            "eval_planner": any(e["subgoals"] for e in episodes),
        }

    if not log:
        log.append(
            {
                "online_episodes": 0,
                "env_steps": 0,
                "grad_steps": 0,
                "online_successes": 0,
                **evaluate(),
            }
        )
        write_log(log, out)
    wandb = WandBLogger(cfg) if cfg.wandb.enable else None
    bar = tqdm(total=cfg.online_episodes, initial=counters["episodes"], desc="Fine-tuning", unit="episode")
    start = time.perf_counter() - counters["wall_s"]
    try:
        while counters["episodes"] < cfg.online_episodes:
            seeds = [cfg.seed + counters["episodes"] + e for e in range(cfg.n_envs)]
            episodes, timing = tuner.run_episodes(vec, pre, post, seeds, explore=True, record=True)
            steps = sum(e["steps"] for e in episodes)
            counters["online_successes"] += sum(e["success"] for e in episodes)
            counters["env_s"] += timing["env_s"]
            counters["policy_s"] += timing["policy_s"]
            t0 = time.perf_counter()
            train_actor = counters["episodes"] + cfg.n_envs > cfg.actor_warmup_episodes
            for _ in range(max(1, round(steps * cfg.updates_per_step))):
                info = tuner.gradient_step(train_actor=train_actor)
                update_means.add(info)
                counters["grad_steps"] += 1
            counters["update_s"] += time.perf_counter() - t0
            counters["episodes"] += cfg.n_envs
            counters["env_steps"] += steps
            counters["wall_s"] = time.perf_counter() - start
            if wandb:
                wandb.log_dict(info | {"env_steps": counters["env_steps"]}, step=counters["episodes"])
            if counters["episodes"] % cfg.eval_every == 0:
                log.append(
                    {
                        "online_episodes": counters["episodes"],
                        "env_steps": counters["env_steps"],
                        "grad_steps": counters["grad_steps"],
                        "online_successes": counters["online_successes"],
                        **evaluate(),
                    }
                    | reward_check(tuner.online_episodes)
                    | update_means.pop()
                )
                write_log(log, out)
                write_episodes(tuner.online_episodes, out)
                if wandb:
                    wandb.log_dict(log[-1], step=counters["episodes"], mode="eval")
            if counters["episodes"] % cfg.save_every == 0 or counters["episodes"] == cfg.online_episodes:
                save_checkpoint(out, tuner, pre, post, counters["episodes"], log, counters, update_means, cfg)
            bar.update(cfg.n_envs)
            acting_s = max(counters["env_s"] + counters["policy_s"], 1e-9)
            bar.set_postfix(
                env_steps_s=f"{counters['env_steps'] / acting_s:.0f}",
                success=f"{log[-1]['success_rate']:.0%}",
                online_solved=f"{counters['online_successes']}/{counters['episodes']}",
            )
    finally:
        bar.close()
        vec.close()
    wall, evaluated = counters["wall_s"], log[-1]["online_episodes"]
    when = f"after {evaluated} online episodes" if evaluated else "before any online episode (the start)"
    print(
        f"fine-tuned for {counters['episodes']} episodes ({counters['env_steps']} env steps, "
        f"{counters['grad_steps']} gradient steps) in {wall:.0f} s; {counters['online_successes']} of the "
        f"online episodes solved the task; success rate {log[-1]['success_rate']:.0%} at the last "
        f"evaluation, {when} (every --eval_every={cfg.eval_every})"
    )
    print(json.dumps({k: round(v, 2) if isinstance(v, float) else v for k, v in counters.items()}))
    write_log(log, out)  # a run with nothing left to do (the winner of --candidates at its budget) too
    write_episodes(tuner.online_episodes, out)
    report_reward_check(tuner.online_episodes, out)
    return tuner, pre, post
