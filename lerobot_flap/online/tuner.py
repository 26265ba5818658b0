"""One fine-tuning run's state and its two steps (paper Sec. 3.3, appendix B): ``FineTuner``.

The loop (:mod:`.loop`) alternates:

1. collect ``n_envs`` episodes in a vector of envs: at each reset the planner plans subgoals from the
   observation and the goal image, and the policy (sampling from pi) pursues them with switching as in
   ``lerobot-eval``; every frame's VQ-VAE codes, action and commanded subgoal go to the replay buffer;
2. take gradient steps on Q, V and pi only (the encoder, backbone and affordance model are frozen), on
   batches mixing offline frames (goals relabeled as in pre-training) and online frames (next / future /
   commanded goals), with the reward 0 if cos(mu_{s'}, z_g) >= eps else -1;
3. every ``eval_every`` episodes, measure the success rate on a fixed set of seeded episodes.
"""

import copy
import time
from dataclasses import dataclass

import numpy as np
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.envs.utils import preprocess_observation
from lerobot.processor import NormalizerProcessorStep, TransitionKey, create_transition
from lerobot.utils.constants import ACTION, OBS_STATE
from torch import Tensor

from ..data.relabel import sample_goals
from ..latent_update import LatentBatch, finetune_terms, frame_codes, latent_batch
from ..rewards import cosine
from .buffer import TrajectoryBuffer

TRAINED_PREFIXES = ("critic.", "value.", "actor.")  # what fine-tuning updates; the rest stays frozen


def freeze_representation(policy) -> list[torch.nn.Parameter]:
    """Freeze the backbone, encoder and affordance model; return the Q, V and pi parameters to train."""
    trained = []
    for name, p in policy.named_parameters():
        p.requires_grad_(name.startswith(TRAINED_PREFIXES))
        if p.requires_grad:
            trained.append(p)
    return trained


@dataclass(kw_only=True)
class Mixing:
    """What a fine-tuning batch holds (``FinetuneConfig``'s fields of the same names)."""

    batch_size: int
    offline_fraction: float  # share of offline frames (paper: 0.6)
    next_fraction: float  # goals s_{t+1} (offline and online)
    future_fraction: float  # online goals: a future frame of the trajectory; the rest are the commanded ones


@dataclass(kw_only=True)
class OfflineTransitions:
    """The offline frames mixed into fine-tuning, aligned with the pre-training feature cache (N frames)."""

    actions: Tensor  # (N, A) normalized as the checkpoint's preprocessor does
    valid: Tensor  # (N,) bool: frames of the selected episodes that have a successor (can be s_t)
    states: Tensor | None = None  # (N, S) standardized, when the actor reads the state (policy.use_state)

    @classmethod
    def from_dataset(
        cls,
        dataset: LeRobotDataset,
        normalizer: NormalizerProcessorStep,
        *,
        episodes: list[int] | None = None,
        use_state: bool = False,
    ) -> "OfflineTransitions":
        """Every frame's action (and state) through the checkpoint's own ``normalizer``; ``episodes``: the
        episodes whose frames may be drawn (default: all)."""
        table = dataset.hf_dataset.data.table
        actions = torch.as_tensor(table.column(ACTION).to_pylist(), dtype=torch.float32)
        observation = {}
        if use_state:
            observation[OBS_STATE] = torch.as_tensor(table.column(OBS_STATE).to_pylist(), dtype=torch.float32)
        normalized = normalizer(create_transition(observation=observation, action=actions))
        n = len(actions)
        episode_index = torch.as_tensor(table.column("episode_index").to_numpy())
        keep = (
            torch.ones(n, dtype=torch.bool)
            if episodes is None
            else torch.isin(episode_index, torch.tensor(episodes))
        )
        last = torch.zeros(n, dtype=torch.bool)
        last[torch.as_tensor(dataset.meta.episodes["dataset_to_index"]) - 1] = True
        states = normalized[TransitionKey.OBSERVATION][OBS_STATE] if use_state else None
        actions = normalized[TransitionKey.ACTION].clamp(-1, 1)  # MIN_MAX: in [-1, 1] up to rounding
        return cls(actions=actions, valid=keep & ~last, states=states)


class FineTuner:
    """Holds the frozen policy, the offline cache, the online buffer and the optimizer of one run."""

    def __init__(
        self,
        policy,
        offline: OfflineTransitions,
        *,
        mixing: Mixing,
        reward_threshold: float,
        offline_reward: str = "pretraining",
        explore_std_scale: float = 1.0,
        fraction_planning: float = 1.0,
        trust_region: float = 0.0,
        lr: float,
        seed: int,
    ):
        """``reward_threshold``: eps of the fine-tuning reward, 0 where cos(mu_{s'}, z_g) >= eps, else -1;
        ``offline_reward``: the offline frames' rule (``finetune_terms``); ``explore_std_scale``: the factor
        on pi's std in exploring episodes; ``fraction_planning``: the chance that an exploring episode follows
        planned subgoals (the policy's ``use_planner``), not the goal image alone; ``trust_region``: the
        weight of E[KL(pre-trained pi || pi)] in pi's loss (0: none), the pre-trained pi being the policy's
        actor as it is now."""
        self.policy, self.mixing = policy, mixing
        self.trust_region = trust_region
        self.anchor = copy.deepcopy(policy.actor).requires_grad_(False) if trust_region > 0 else None
        self.explore_std_scale, self.fraction_planning = explore_std_scale, fraction_planning
        self.reward_threshold, self.offline_reward = reward_threshold, offline_reward
        self.cache = policy.feature_cache()  # the offline frames' codes (built once; the backbone is frozen)
        self.offline = offline
        self.offline_index = torch.nonzero(offline.valid).squeeze(1)
        cfg = policy.config
        if cfg.use_state and offline.states is None:
            raise ValueError(
                "policy.use_state: the offline transitions need the frames' states (use_state=True)."
            )
        self.buffer = TrajectoryBuffer(
            cfg.grid_size, cfg.action_dim, cfg.encoder.latent_dim, state_dim=cfg.state_dim
        )
        self.optimizer = torch.optim.Adam(freeze_representation(policy), lr=lr, foreach=True)
        self.generator = torch.Generator().manual_seed(seed)  # batches and relabeling
        self.online_episodes: list[dict] = []  # a record per exploring episode (``run_episodes``)
        self.explore_generator = torch.Generator(device=policy.num_updates.device).manual_seed(seed + 1)

    # --- one gradient step ---------------------------------------------------------------------------

    def sample_batch(self) -> tuple[Tensor, Tensor, Tensor, Tensor, Tensor]:
        """Frame indices of a mixed batch: offline ``(t, goal)``, online ``(t, goal)`` and the online
        samples whose goal is the commanded one. Online samples start once the buffer has a transition."""
        m, g = self.mixing, self.generator
        n_on = 0 if self.buffer.num_transitions == 0 else int(round(m.batch_size * (1 - m.offline_fraction)))
        n_off = m.batch_size - n_on
        off = self.offline_index[torch.randint(len(self.offline_index), (n_off,), generator=g)]
        off_goal, _ = sample_goals(off, self.cache.episode_end, next_fraction=m.next_fraction, generator=g)
        on = self.buffer.sample_transitions(n_on, g) if n_on else torch.zeros(0, dtype=torch.long)
        on_goal, commanded = sample_goals(
            on,
            self.buffer.episode_end,
            next_fraction=m.next_fraction,
            future_fraction=m.future_fraction,
            generator=g,
        )
        return off, off_goal, on, on_goal, commanded

    def latent_batch(self) -> LatentBatch:
        """A mixed batch (``sample_batch``) in the frozen backbone's feature space, on the policy's device."""
        policy, device = self.policy, self.policy.num_updates.device
        off, off_goal, on, on_goal, commanded = self.sample_batch()
        codes = torch.cat(
            [frame_codes(self.cache.codes, off, off_goal), frame_codes(self.buffer.codes, on, on_goal)], dim=1
        ).to(device)  # (3, B, h, w): s_t, g, s_{t+1}
        state = None
        if policy.config.use_state:
            state = torch.cat([self.offline.states[off], self.buffer.states[on]]).to(device)
        offline_rows = torch.zeros(len(off), dtype=torch.bool)
        return latent_batch(
            policy.backbone,
            codes,
            action=torch.cat([self.offline.actions[off], self.buffer.actions[on]]).to(device),
            goal_is_next=torch.cat([off_goal == off + 1, on_goal == on + 1]).to(device),
            state=state,
            commanded=torch.cat([offline_rows, commanded]).to(device),
            online=(torch.arange(len(off) + len(on)) >= len(off)).to(device),
            commanded_goal=torch.cat(
                [torch.zeros(len(off), self.buffer.goals.shape[1]), self.buffer.goals[on]]
            ).to(device),
        )

    def gradient_step(self, *, train_actor: bool = True) -> dict:
        """One gradient step of Q, V and pi (``train_actor=False``: Q and V only, a critic warm-up) on a mixed
        batch; the target Qs follow by Polyak averaging."""
        terms, info = finetune_terms(
            self.policy,
            self.latent_batch(),
            reward_threshold=self.reward_threshold,
            offline_reward=self.offline_reward,
            generator=self.explore_generator,
            anchor=self.anchor,
            trust_region=self.trust_region,
        )
        if not train_actor:  # pi's terms out: pi and its Adam state stay as they are
            terms.pop("actor")
            terms.pop("trust_region", None)
        loss = sum(terms.values())
        self.optimizer.zero_grad()
        loss.backward()
        self.optimizer.step()
        self.policy.update()  # Polyak-averages the target Qs
        info["loss"] = loss.item()
        return info

    # --- episodes ------------------------------------------------------------------------------------

    @torch.no_grad()
    def run_episodes(
        self, vec_env, preprocessor, postprocessor, seeds: list[int], *, explore: bool, record: bool
    ) -> tuple[list[dict], dict]:
        """Run one episode in each env of ``vec_env`` (seeded). Returns a record per episode, ``success``
        (the env's), ``steps``, ``max_goal_cosine`` (the highest cos(mu_z, goal image's mu_z) over the
        frames after the first: the online reward toward the goal fires where it is >= ``reward_threshold``)
        and ``subgoals`` (whether pi pursued any target other than the goal image: planned subgoals), and the
        timings."""
        policy, n = self.policy, vec_env.num_envs
        timing = {"env_s": 0.0, "policy_s": 0.0}
        t0 = time.perf_counter()
        obs, _ = vec_env.reset(seed=seeds)
        timing["env_s"] += time.perf_counter() - t0
        policy.reset()
        frames, states = [[] for _ in range(n)], [[] for _ in range(n)]
        actions, goals = [[] for _ in range(n)], [[] for _ in range(n)]
        ended, closed = np.zeros(n, bool), np.zeros(n, bool)
        success, steps = np.zeros(n, bool), np.zeros(n, int)
        max_goal_cosine = np.full(n, -1.0)
        followed_subgoals = np.zeros(n, bool)  # pursued a target other than the goal image
        planning = None  # every env follows the plan (use_planner), drawn per episode below that
        if explore and self.fraction_planning < 1.0:
            device = self.explore_generator.device
            planning = torch.rand(n, generator=self.explore_generator, device=device) < self.fraction_planning
        while True:
            t0 = time.perf_counter()
            batch = preprocessor(preprocess_observation(obs))
            action, codes, target, z, z_goal = policy.act(
                batch,
                explore=explore,
                std_scale=self.explore_std_scale,
                generator=self.explore_generator,
                planning=planning,
            )
            timing["policy_s"] += time.perf_counter() - t0
            to_goal = cosine(z, z_goal).cpu().numpy()
            followed_subgoals |= ~ended & (target != z_goal).any(-1).cpu().numpy()
            max_goal_cosine = np.where(
                ~closed & (steps > 0), np.maximum(max_goal_cosine, to_goal), max_goal_cosine
            )
            for e in range(n):
                if closed[e]:
                    continue
                frames[e].append(codes[e].cpu())
                if policy.config.use_state:
                    states[e].append(batch[OBS_STATE][e].cpu())
                if ended[e]:
                    closed[e] = True  # its final observation is recorded
                else:
                    actions[e].append(action[e].cpu())
                    goals[e].append(target[e].cpu())
            if closed.all():
                break
            t0 = time.perf_counter()
            obs, _, terminated, truncated, info = vec_env.step(postprocessor(action).cpu().numpy())
            timing["env_s"] += time.perf_counter() - t0
            just = ~ended & (terminated | truncated)
            success |= ~ended & np.asarray(info.get("is_success", np.zeros(n, bool)), bool)
            steps += ~ended
            ended |= just
        episodes = [
            {"success": bool(s), "steps": int(k), "max_goal_cosine": round(float(c), 4), "subgoals": bool(u)}
            for s, k, c, u in zip(success, steps, max_goal_cosine, followed_subgoals, strict=True)
        ]
        if record:
            for e, (seed, episode) in enumerate(zip(seeds, episodes, strict=True)):
                self.buffer.add(
                    torch.stack(frames[e]),
                    torch.stack(actions[e]),
                    torch.stack(goals[e]),
                    torch.stack(states[e]) if policy.config.use_state else None,
                )
                fired = episode["max_goal_cosine"] >= self.reward_threshold
                self.online_episodes.append(
                    {"episode": len(self.online_episodes), "seed": seed, **episode, "reward_fired": fired}
                )
        return episodes, timing

    # --- state ---------------------------------------------------------------------------------------

    def state_dict(self) -> dict:
        return {
            "buffer": self.buffer.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "generator": self.generator.get_state(),
            "explore_generator": self.explore_generator.get_state(),
            "online_episodes": list(self.online_episodes),
        }

    def load_state_dict(self, state: dict) -> None:
        self.buffer.load_state_dict(state["buffer"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.generator.set_state(state["generator"])
        self.explore_generator.set_state(state["explore_generator"])
        self.online_episodes = list(state.get("online_episodes", []))  # runs saved before the records
