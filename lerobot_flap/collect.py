"""Broad, reward-free offline data from the scripted experts (``lerobot-flap-collect``).

Tasks are MetaWorld v3 tasks and the tabletop scene's single behaviours (``tabletop-drawer-open``, ...,
see :mod:`lerobot_flap.envs.tabletop`), freely mixed in one dataset. For every (task, camera) pair not
held out, runs the task's scripted expert with Gaussian action noise
and occasional random-action segments, and writes a LeRobotDataset v3 (``dtype: image`` frames at
``image_size``, 4-d actions, the 4-d state, the task name). Scenes differ by camera and, when
``randomize_appearance`` is on, by a recoloured appearance drawn per episode (and with
``randomize_viewpoint``, by a moved camera pose). Which task, camera, appearance, viewpoint and seed made each
episode is recorded in ``meta/flap_episodes.jsonl`` (see
:func:`lerobot_flap.data.episode_records.select_episodes`).

Interrupted (Ctrl-C, SIGTERM), it finalizes the dataset with the completed episodes; ``--resume=true``
continues the same plan where it stopped, so an interrupted and resumed run holds the same episodes as an
uninterrupted one. ``--num_processes=N`` rolls the episodes out in N processes (rendering is most of the
work) while this one writes them in the plan's order: the dataset is the same for any N.
"""

import contextlib
import json
import logging
import multiprocessing
import shutil
import signal
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from tqdm import tqdm

from .data.episode_records import read_episode_records, write_episode_records
from .envs.configs import IMAGE_KEY
from .envs.metaworld_goal import GoalMetaWorldEnv, check_task_and_camera
from .envs.suites import suite_of
from .envs.tabletop import COMPOSITE_TASKS, TABLETOP_TASKS, TabletopLayout
from .errors import check, check_dataset_output, check_same_plan
from .utils import interrupts_deferred

PLAN_FILE = "meta/flap_collection_plan.json"  # the command's plan fields, checked by --resume=true
SUMMARY_FILE = (
    "meta/flap_collection_summary.json"  # per task: how often, and when, the noisy expert succeeded
)


@dataclass
class CollectConfig:
    """Broad, reward-free offline data: noisy scripted-expert episodes over a (task, camera) grid (each
    field's comment is its ``--help`` line)."""

    repo_id: str = "local/mw_broad"  # the dataset's repo id (a local name unless pushed later)
    root: Path | None = None  # where the dataset is written; must not exist unless --resume=true
    # MetaWorld v3 task names and tabletop behaviours (tabletop-drawer-open, tabletop-drawer-close,
    # tabletop-push-puck, tabletop-push-block, tabletop-reach)
    tasks: list[str] = field(
        default_factory=lambda: [
            "drawer-open-v3",
            "drawer-close-v3",
            "button-press-v3",
            "push-v3",
            "reach-v3",
        ]
    )
    # MetaWorld camera names (topview, corner, corner2, corner3, behindGripper, gripperPOV)
    cameras: list[str] = field(default_factory=lambda: ["corner", "corner2", "corner3"])
    # task@camera pairs to leave out (the target interactions in the target scene)
    holdout: list[str] = field(default_factory=list)
    episodes_per_pair: int = 20  # episodes per (task, camera) pair
    # per-task overrides of episodes_per_pair, e.g. '{"push-v3": 300}': more demonstrations where a task needs
    # them (a small object to localize) without growing the rest
    episodes_per_task: dict[str, int] = field(default_factory=dict)
    image_size: int = 48  # side of the stored images, in pixels
    episode_length: int = 150  # steps per episode
    action_noise: float = 0.1  # std of the Gaussian noise added to the expert's actions
    random_segment_prob: float = 0.02  # per-step chance of starting a segment of uniformly random actions
    random_segment_length: int = 10  # steps of such a segment
    # draw the scene's look per episode among num_appearances looks: MetaWorld's own (appearance=-1, what
    # --env.type=flap_metaworld shows unless told otherwise) and the recoloured variants 0 ..
    # num_appearances-2
    randomize_appearance: bool = True
    num_appearances: int = 8  # how many looks to draw from, MetaWorld's own included
    # draw the camera's pose per episode among num_viewpoints: where MetaWorld mounts it (viewpoint=-1, what
    # --env.type=flap_metaworld uses unless told otherwise) and the variants 0 .. num_viewpoints-2, each
    # shifted up to 10 cm and turned up to 10 degrees. Data that shows each behaviour from more views is what
    # a policy needs to carry it to a camera it never saw with it.
    randomize_viewpoint: bool = False
    num_viewpoints: int = 8  # how many camera poses to draw from, MetaWorld's own included
    seed: int = 0  # makes the whole plan (episode seeds, appearances, viewpoints, noise) repeatable
    fps: int = 10  # the dataset's frame rate
    resume: bool = False  # continue an interrupted collection at root
    # processes rolling episodes out (each renders its own frames); this one writes them in the plan's order,
    # so the dataset does not depend on it. About one per CPU core.
    num_processes: int = 1
    # the tabletop scene's randomization ranges (as --env.layout of flap_metaworld)
    layout: TabletopLayout = field(default_factory=TabletopLayout)

    def validate(self) -> list[dict]:
        """Check every field before any work; return the episode plan (a UsageError naming the flag if
        bad)."""
        check(self.root is not None, "root", None, "required: the folder the dataset is written to")
        check(
            bool(self.tasks), "tasks", self.tasks, "list one or more tasks, e.g. '[reach-v3,drawer-open-v3]'"
        )
        check(
            bool(self.cameras), "cameras", self.cameras, "list one or more cameras, e.g. '[corner,corner3]'"
        )
        for task in self.tasks:
            for camera in self.cameras:
                check_task_and_camera(task, camera, task_flag="tasks", camera_flag="cameras")
            single = ", ".join(t for t in TABLETOP_TASKS if t not in COMPOSITE_TASKS)
            check(
                task not in COMPOSITE_TASKS,
                "tasks",
                task,
                f"a composite target; broad data holds single behaviours only: use {single}",
            )
        if self.uses_layout:
            self.layout.check()
        pairs = {f"{t}@{c}" for t in self.tasks for c in self.cameras}
        for h in self.holdout:
            check(
                h in pairs,
                "holdout",
                h,
                f"matches no (task, camera) pair; pairs are 'task@camera' among {sorted(pairs)}",
            )
        check(
            len(set(self.holdout)) < len(pairs),
            "holdout",
            self.holdout,
            "holds out every (task, camera) pair: nothing would be collected; keep at least one pair",
        )
        check(self.episodes_per_pair >= 1, "episodes_per_pair", self.episodes_per_pair, "must be >= 1")
        for task, count in self.episodes_per_task.items():
            check(
                task in self.tasks,
                "episodes_per_task",
                task,
                f"is not among --tasks=[{','.join(self.tasks)}]; list it there too",
            )
            check(count >= 1, "episodes_per_task", f"{task}: {count}", "must be >= 1 episode")
        check(self.episode_length >= 2, "episode_length", self.episode_length, "must be >= 2 steps")
        check(self.image_size >= 8, "image_size", self.image_size, "must be >= 8 pixels (e.g. 48)")
        check(self.action_noise >= 0, "action_noise", self.action_noise, "must be >= 0")
        check(
            0 <= self.random_segment_prob <= 1,
            "random_segment_prob",
            self.random_segment_prob,
            "must be in [0, 1]",
        )
        check(
            self.random_segment_length >= 1,
            "random_segment_length",
            self.random_segment_length,
            "must be >= 1",
        )
        check(
            self.num_appearances >= 1,
            "num_appearances",
            self.num_appearances,
            "must be >= 1 (MetaWorld's own look counts)",
        )
        check(
            self.num_viewpoints >= 1,
            "num_viewpoints",
            self.num_viewpoints,
            "must be >= 1 (MetaWorld's own camera pose counts)",
        )
        check(self.fps >= 1, "fps", self.fps, "must be >= 1")
        check(
            self.num_processes >= 1, "num_processes", self.num_processes, "must be >= 1 (1: no extra process)"
        )
        root = Path(self.root)
        check_dataset_output(root, self.resume)
        if self.resume:
            check_resume_plan(root, self)
        return plan_episodes(self)

    @property
    def uses_layout(self) -> bool:
        """Whether ``layout`` applies to any of the tasks (the tabletop's)."""
        return any(suite_of(task).takes_layout for task in self.tasks if suite_of(task))

    def plan_fields(self) -> dict:
        """What decides the episodes and their frames: saved at the start, compared on ``--resume=true``."""
        fields = (
            "tasks",
            "cameras",
            "holdout",
            "episodes_per_pair",
            "image_size",
            "episode_length",
            "action_noise",
            "random_segment_prob",
            "random_segment_length",
            "randomize_appearance",
            "num_appearances",
            "seed",
            "fps",
        )
        plan = {name: getattr(self, name) for name in fields}
        if self.episodes_per_task:  # only when set: collections made before the field resume unchanged
            plan["episodes_per_task"] = dict(self.episodes_per_task)
        if self.randomize_viewpoint:  # likewise
            plan.update(randomize_viewpoint=True, num_viewpoints=self.num_viewpoints)
        if self.uses_layout:
            layout = {k: list(v) if isinstance(v, tuple) else v for k, v in vars(self.layout).items()}
            if not self.layout.random_hand_start:  # collections made before the hand start could vary resume
                del layout["hand_low"], layout["hand_high"]
            if not self.layout.hand_home_fraction:  # likewise, before the home share existed
                del layout["hand_home_fraction"]
            plan["layout"] = layout
        return plan


def check_resume_plan(root: Path, cfg: CollectConfig) -> None:
    """Refuse to resume ``root`` with a command whose plan differs from the one it was started with."""
    path = root / PLAN_FILE
    if not path.exists():  # written by an older version: the stored image size is what can be checked
        shape = json.loads((root / "meta" / "info.json").read_text())["features"][IMAGE_KEY]["shape"]
        check(
            shape[0] == cfg.image_size,
            "image_size",
            cfg.image_size,
            f"the dataset at {root} holds {shape[0]} px frames; resume with --image_size={shape[0]}",
        )
        return
    check_same_plan(
        json.loads(path.read_text()),
        json.loads(json.dumps(cfg.plan_fields())),
        f"the collection at {root}",
        "collect into a new --root",
    )


def plan_episodes(cfg: CollectConfig) -> list[dict]:
    """The ordered list of episodes to collect, a pure function of the config (what makes resume exact)."""
    rng = np.random.default_rng(cfg.seed)
    views = np.random.default_rng([cfg.seed, 1])  # its own stream: turning it on re-draws nothing else
    counts = {task: cfg.episodes_per_task.get(task, cfg.episodes_per_pair) for task in cfg.tasks}
    plan = []
    for round_ in range(max(counts.values())):  # round-robin: an interrupted run holds every task
        for task in cfg.tasks:
            for camera in cfg.cameras:
                if f"{task}@{camera}" in cfg.holdout or round_ >= counts[task]:
                    continue
                spec = {
                    "task": task,
                    "camera": camera,
                    "seed": int(rng.integers(2**31 - 1)),
                    "noise_seed": int(rng.integers(2**31 - 1)),
                    "appearance": int(rng.integers(-1, cfg.num_appearances - 1))
                    if cfg.randomize_appearance
                    else -1,
                }
                if cfg.randomize_viewpoint:
                    spec["viewpoint"] = int(views.integers(-1, cfg.num_viewpoints - 1))
                plan.append(spec)
    return plan


def _features(image_size: int) -> dict:
    return {
        IMAGE_KEY: {
            "dtype": "image",
            "shape": (image_size, image_size, 3),
            "names": ["height", "width", "channels"],
        },
        "observation.state": {
            "dtype": "float32",
            "shape": (4,),
            "names": ["hand_x", "hand_y", "hand_z", "gripper"],
        },
        "action": {"dtype": "float32", "shape": (4,), "names": ["dx", "dy", "dz", "grip"]},
    }


def _run_episode(env: GoalMetaWorldEnv, spec: dict, cfg: CollectConfig) -> tuple[dict, int | None]:
    """Roll out the noisy expert for one planned episode; returns its frames (``image``, ``state`` and
    ``action`` arrays, one row a step) and the number of actions after which the task first counted as
    solved (None: never within the episode)."""
    rng = np.random.default_rng(spec["noise_seed"])
    options = {"render_goal": False, "appearance": spec["appearance"], "viewpoint": spec.get("viewpoint", -1)}
    obs, _ = env.reset(seed=spec["seed"], options=options)
    random_left, success_step = 0, None
    images, states, actions = [], [], []
    for t in range(cfg.episode_length):
        if random_left == 0 and rng.random() < cfg.random_segment_prob:
            random_left = cfg.random_segment_length
        if random_left:
            action, random_left = rng.uniform(-1, 1, 4), random_left - 1
        else:
            action = env.expert_action() + rng.normal(0, cfg.action_noise, 4)
        images.append(obs["pixels"]["image"])
        states.append(obs["agent_pos"])
        actions.append(np.clip(action, -1, 1))
        obs, _, _, _, info = env.step(actions[-1].astype(np.float32))
        if success_step is None and info["is_success"]:
            success_step = t + 1
    frames = {
        "image": np.stack(images),
        "state": np.stack(states).astype(np.float32),
        "action": np.stack(actions).astype(np.float32),
    }
    return frames, success_step


_process_envs: dict[tuple[str, str], GoalMetaWorldEnv] = {}  # one env per (task, camera), kept per process


def _rollout(cfg: CollectConfig, spec: dict) -> tuple[dict, int | None]:
    """One planned episode, in the env of its pair that this process keeps."""
    key = (spec["task"], spec["camera"])
    if key not in _process_envs:
        _process_envs[key] = GoalMetaWorldEnv(
            spec["task"], spec["camera"], cfg.image_size, cfg.episode_length, layout=cfg.layout
        )
    return _run_episode(_process_envs[key], spec, cfg)


def _close_envs() -> None:
    while _process_envs:
        _process_envs.popitem()[1].close()


def _worker_init() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and stops the pool


@contextlib.contextmanager
def _rollouts(cfg: CollectConfig, specs: list[dict]) -> Iterator[Iterator[tuple[dict, int | None]]]:
    """The episodes of ``specs`` in order, rolled out here or by ``cfg.num_processes`` processes, which
    stop when the block ends (finished or interrupted)."""
    if cfg.num_processes == 1:
        try:
            yield (_rollout(cfg, spec) for spec in specs)
        finally:
            _close_envs()
        return
    pool = multiprocessing.get_context("spawn").Pool(cfg.num_processes, initializer=_worker_init)
    try:
        yield pool.imap(partial(_rollout, cfg), specs)
    finally:
        pool.terminate()
        pool.join()


def _write_episode(dataset: LeRobotDataset, frames: dict, task: str) -> None:
    for image, state, action in zip(frames["image"], frames["state"], frames["action"], strict=True):
        dataset.add_frame({IMAGE_KEY: image, "observation.state": state, "action": action, "task": task})


def expert_success_summary(records: list[dict], episode_length: int) -> dict[str, dict]:
    """Per task: in how many episodes the noisy expert solved the task within ``episode_length`` steps, and
    at which step (median and max of the first success). A task whose demonstrations rarely reach success
    teaches FLAP little about its end state: lengthen the episodes or lower the noise."""
    summary = {}
    for task in sorted({r["task"] for r in records}):
        steps = [r.get("success_step") for r in records if r["task"] == task]
        solved = sorted(s for s in steps if s is not None)
        summary[task] = {
            "episodes": len(steps),
            "solved": len(solved),
            "episode_length": episode_length,
            "median_success_step": solved[len(solved) // 2] if solved else None,
            "max_success_step": solved[-1] if solved else None,
        }
    return summary


def _report_expert_success(summary: dict[str, dict]) -> None:
    for task, s in summary.items():
        line = (
            f"{task}: the noisy expert solved {s['solved']}/{s['episodes']} episodes within "
            f"{s['episode_length']} steps"
        )
        if s["solved"]:
            line += f" (first success at step {s['median_success_step']} median, {s['max_success_step']} max)"
        print(line)
        if s["solved"] < 0.8 * s["episodes"]:
            logging.warning(
                f"{task}: only {s['solved']}/{s['episodes']} demonstrations reach success within "
                f"episode_length={s['episode_length']}; lengthen --episode_length or lower --action_noise."
            )


def collect(cfg: CollectConfig) -> Path:
    plan = cfg.validate()
    root = Path(cfg.root)
    if cfg.resume:
        dataset = LeRobotDataset.resume(cfg.repo_id, root=root, image_writer_threads=2)
        done = dataset.meta.total_episodes
        records = read_episode_records(root, missing_ok=True)[:done]
    else:
        if root.exists():  # an empty folder (validate checked): LeRobot creates the root itself
            root.rmdir()
        dataset = LeRobotDataset.create(
            cfg.repo_id,
            fps=cfg.fps,
            features=_features(cfg.image_size),
            root=root,
            use_videos=False,
            image_writer_threads=2,
        )
        (root / PLAN_FILE).write_text(json.dumps(cfg.plan_fields(), indent=2) + "\n")
        done, records = 0, []
    bar = tqdm(
        total=len(plan) * cfg.episode_length,
        initial=done * cfg.episode_length,
        desc="Collecting",
        unit="frame",
        dynamic_ncols=True,
    )
    start = time.perf_counter()
    first = done
    try:
        with _rollouts(cfg, plan[done:]) as episodes:
            for i, (frames, success_step) in enumerate(episodes, start=done):
                bar.update(cfg.episode_length)
                with interrupts_deferred():
                    _write_episode(dataset, frames, plan[i]["task"])
                    dataset.save_episode()
                    records.append({"episode_index": i, **plan[i], "success_step": success_step})
                    done = i + 1
                bar.set_postfix(
                    episodes=f"{done}/{len(plan)}",
                    fps=f"{((done - first) * cfg.episode_length) / (time.perf_counter() - start):.0f}",
                )
    except KeyboardInterrupt:
        dataset.clear_episode_buffer()
        raise
    finally:
        bar.close()
        if done == 0 and not cfg.resume:  # nothing finished: leave nothing that blocks the next attempt
            shutil.rmtree(root, ignore_errors=True)
        else:
            dataset.finalize()
            write_episode_records(root, records)
            summary = expert_success_summary(records, cfg.episode_length)
            (root / SUMMARY_FILE).write_text(json.dumps(summary, indent=2) + "\n")
    _report_expert_success(summary)
    print(f"Collected {done}/{len(plan)} episodes ({done * cfg.episode_length} frames) at {root}.")
    return root
