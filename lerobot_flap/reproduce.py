"""The paper's comparisons as one resumable pipeline of real commands (``lerobot-flap-reproduce``).

Stages, each a console script run in a subprocess, each in its own folder under ``<output_dir>/stages``:

1. ``collect``: the broad data (``lerobot-flap-collect``) with the target pairs held out, or a reused dataset;
2. ``train/<method>/seed<k>``: pre-training with ``lerobot-train --policy.type=flap`` for every method:
   ``flap`` (broad data), ``gcbc`` (the same networks with every AWR weight 1), ``target_data`` (only the
   target scene's episodes, ``--dataset.episodes``) and ``vib<alpha>`` (``encoder.vib_alpha`` sweep);
3. ``eval/...``: ``lerobot-eval`` on the seen pairs and on each target, planner on and off (planner
   off is the paper's Model-Free baseline), on seeds the collection never used; a checkpoint's evaluations
   run side by side, one per CPU core (``--evals_side_by_side``), their output in their logs only;
4. ``finetune/<flap|model_free>/seed<k>/<target>``: ``lerobot-flap-finetune`` from the ``flap`` checkpoint on
   each target, planner on (FLAP) and off (Model-Free), then ``lerobot-eval`` of both, side by side; with
   ``--candidates=n``, after ``train/flap/seed<k>/candidate<i>`` (the latent stage again, i < n), both choose
   among the n checkpoints (``lerobot-flap-finetune --candidates``).

A stage whose ``stage.json`` exists is reused; one without (killed, failed) is cleared and run again, so a
killed pipeline resumes with ``--resume=true``. A stage's output, progress bars included, shows on stderr as
it runs and is kept in its ``log.txt``; each ``stage.json`` records the exact command and its wall time.
``results.json``, ``results.md`` and the figures are rebuilt from them at the end.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from .data.episode_records import read_episode_records, select_episodes
from .envs.metaworld_goal import check_task_and_camera
from .envs.tabletop import COMPOSITE_TASKS
from .errors import RunFailed, UsageError, check, check_dataset_root, check_same_plan
from .online.config import SELECTION_FILE
from .utils import interrupts_deferred, run_side_by_side

PLAN_FILE = "plan.json"  # the fields a resumed run must keep (ReproduceConfig.plan)
LAST_CHECKPOINT = Path("checkpoints") / "last" / "pretrained_model"  # inside a lerobot-train output_dir
EVAL_SEED = 900_000_000  # lerobot-eval seeds: checked against every seed the collection used
METHODS = ("flap", "gcbc", "target_data")  # the pre-trained methods, beside the vib<alpha> sweep


@dataclass
class ReproduceConfig:
    """The paper's comparisons in one resumable run (each field's comment is its ``--help`` line)."""

    output_dir: Path = Path("outputs/reproduce")  # where every stage, log and result lands
    resume: bool = False  # reuse the finished stages of an earlier run in output_dir
    # the lerobot-flap-collect config of the broad data (target is added to its holdout)
    collect_config: Path | None = Path("configs/collect_broad.json")
    collect_args: list[str] = field(default_factory=list)  # extra collector flags: '[--episodes_per_pair=10]'
    data_root: Path | None = None  # reuse this collected dataset (its repo id: repo_id) instead of collecting
    repo_id: str = "local/mw_broad"  # the dataset's repo id
    # the task@camera pairs every method is compared on, none of them in the data: a pair the collection
    # has is held out of it (the paper's held-out scene); a composite tabletop task (flap-task-a, -b, -c:
    # the paper's Tasks A, B, C) is never collected, only its single behaviours are
    targets: list[str] = field(default_factory=lambda: ["drawer-open-v3@corner3"])
    # task@camera pairs in the data to evaluate on (the seen-pairs check)
    seen: list[str] = field(default_factory=lambda: ["drawer-open-v3@corner", "reach-v3@corner"])
    # the methods evaluated on the seen pairs too (every method is evaluated on the targets): FLAP and
    # goal-conditioned BC beside it. target_data saw none of the seen scenes, and a VIB alpha is compared on
    # the targets: their seen-pair cells cost evaluations the comparison does not use.
    seen_methods: list[str] = field(default_factory=lambda: ["flap", "gcbc"])
    # among flap, gcbc (goal-conditioned BC: AWR weights all 1), target_data (the target scene's episodes
    # only: the targets' camera, one for all); vib_alphas adds one method per alpha
    methods: list[str] = field(default_factory=lambda: list(METHODS))
    vib_alphas: list[float] = field(default_factory=list)  # the encoder.vib_alpha sweep (paper: 0 .. 10)
    # gcbc and the vib<alpha> runs reuse the flap run's trained VQ-VAE (same seed,
    # --policy.backbone.init_from) and train only the latent stage, for as many steps as flap's: the released
    # code pre-trains the VQ-VAE once, and the comparison then isolates the AWR weights or the VIB alpha (and
    # saves a backbone stage per run). false: each trains its own. target_data always trains its own (its
    # data is the target scene's).
    share_backbone: bool = True
    seeds: list[int] = field(default_factory=lambda: [1000])  # pre-training and fine-tuning seeds
    train_args: list[str] = field(default_factory=list)  # lerobot-train flags of every method (steps, sizes)
    eval_episodes: int = 50  # lerobot-eval episodes per cell
    eval_batch_size: int = 10  # lerobot-eval envs per batch
    episode_length: int = 400  # steps per evaluation and fine-tuning episode
    # a checkpoint's evaluations run this many at once, each on one thread with its envs in its own process
    # (--eval.use_async_envs=false); 0: one per CPU core; 1: one at a time with LeRobot's defaults (a worker
    # process per env, torch's threads). On this 2-core machine two cells of 50 episodes of 200 steps take
    # 112 s side by side, against 309 s one after the other (benchmarks/eval_side_by_side.py). The episodes
    # and their seeds are the same either way.
    evals_side_by_side: int = 0
    finetune: bool = True  # run the fine-tuning stages (FLAP, and Model-Free: the planner off)
    finetune_args: list[str] = field(default_factory=list)  # lerobot-flap-finetune flags of both methods
    # flags added to Model-Free's fine-tuning only, after finetune_args (a later flag wins), so the baseline
    # can be tuned on its own: e.g. '[--policy.iql.awr_beta=1.0]', the AWR beta at which Model-Free
    # fine-tunes best while FLAP keeps its checkpoint's 0.01 (results/finetune_beta)
    model_free_finetune_args: list[str] = field(default_factory=list)
    # pre-trained candidates per seed that fine-tuning chooses among (lerobot-flap-finetune --candidates, FLAP
    # and Model-Free alike, on the budget of finetune_args' --online_episodes): 1, the flap run alone; n > 1
    # adds n - 1 runs of its latent stage alone on its VQ-VAE (train/flap/seed<k>/candidate<i>, seeded
    # k + 10000 (i - 1)). A checkpoint's held-out success is a draw of its latent stage, which fine-tuning
    # keeps (results/latent_rerun); the choice reads only the fine-tuning reward (results/candidate_selection)
    candidates: int = 1

    def __post_init__(self):
        unknown = sorted(set(self.methods) - set(METHODS))
        check(
            not unknown,
            "methods",
            self.methods,
            f"{unknown} unknown: choose among {', '.join(METHODS)} (and --vib_alphas for the VIB sweep)",
        )
        check(bool(self.targets), "targets", self.targets, "must hold at least one task@camera pair")
        check(
            len(set(self.targets)) == len(self.targets),
            "targets",
            self.targets,
            "names a pair twice: list each target once",
        )
        for flag, pairs in (("targets", self.targets), ("seen", self.seen)):
            for pair in pairs:
                check(
                    pair.count("@") == 1,
                    flag,
                    pair,
                    "is not a 'task@camera' pair (e.g. drawer-open-v3@corner3)",
                )
                check_task_and_camera(*pair.split("@"), task_flag=flag, camera_flag=flag)
        cameras = sorted({pair.split("@")[-1] for pair in self.targets})
        check(
            "target_data" not in self.methods or len(cameras) <= 1,
            "methods",
            self.methods,
            f"target_data trains on the target scene's episodes, but the targets are in {len(cameras)} "
            f"scenes ({', '.join(cameras)}): drop target_data, or give targets of one camera",
        )
        both = sorted(set(self.targets) & set(self.seen))
        check(
            not both,
            "seen",
            self.seen,
            f"holds the targets {both}, which are not in the data: a target cannot be a seen pair",
        )
        names = {*METHODS, *(f"vib{a:g}" for a in self.vib_alphas)}
        unknown = sorted(set(self.seen_methods) - names)
        check(
            not unknown,
            "seen_methods",
            self.seen_methods,
            f"{unknown} unknown: choose among {sorted(names)} (a VIB run is named vib<alpha>)",
        )
        check(bool(self.seeds), "seeds", self.seeds, "must hold at least one seed")
        check(all(a >= 0 for a in self.vib_alphas), "vib_alphas", self.vib_alphas, "must be >= 0")
        for name in ("eval_episodes", "eval_batch_size", "episode_length"):
            check(getattr(self, name) >= 1, name, getattr(self, name), "must be >= 1")
        check(
            self.evals_side_by_side >= 0,
            "evals_side_by_side",
            self.evals_side_by_side,
            "must be >= 0 (0: one evaluation per CPU core)",
        )
        check(
            not self.finetune or "flap" in self.methods,
            "finetune",
            "true",
            "fine-tuning starts from the 'flap' checkpoint: keep 'flap' in --methods or pass "
            "--finetune=false",
        )
        check(self.candidates >= 1, "candidates", self.candidates, "must be >= 1 (1: the flap run alone)")
        check(
            self.candidates == 1 or self.finetune,
            "candidates",
            self.candidates,
            "are chosen among by fine-tuning: pass --finetune=true, or --candidates=1",
        )
        check(
            self.data_root is not None or self.collect_config is not None,
            "collect_config",
            None,
            "give --collect_config (to collect the broad data) or --data_root (to reuse a dataset)",
        )
        if self.data_root is None:
            check(
                Path(self.collect_config).is_file(),
                "collect_config",
                self.collect_config,
                "is not a file (e.g. configs/collect_broad.json)",
            )
        check_dataset_root(self.data_root, "data_root")

    def plan(self) -> dict:
        """What a finished stage's result depends on: a resumed run must keep these (methods, seeds and seen
        pairs may change: they add or skip stages, each recorded by its own command)."""
        fields = (
            "collect_config",
            "collect_args",
            "data_root",
            "repo_id",
            "targets",
            "train_args",
            "share_backbone",
            "eval_episodes",
            "eval_batch_size",
            "episode_length",
            "finetune_args",
            "model_free_finetune_args",
            "candidates",
        )
        return json.loads(json.dumps({name: getattr(self, name) for name in fields}, default=str))

    def side_by_side(self) -> int:
        """How many evaluations run at once (``evals_side_by_side``, 0 resolved to the CPU cores)."""
        return self.evals_side_by_side or os.cpu_count() or 1

    def all_methods(self) -> list[str]:
        """Every pre-trained method, ``flap`` first (the others may reuse its backbone)."""
        methods = sorted(self.methods, key=lambda m: m != "flap")
        return methods + [f"vib{a:g}" for a in self.vib_alphas]

    def evaluations(self, method: str) -> list[tuple[str, bool]]:
        """``(pair, planner)`` cells ``method`` is evaluated on after pre-training: the seen pairs with the
        policy alone (for ``seen_methods``), each target with the planner on (FLAP) and off (Model-Free)."""
        seen = self.seen if method in self.seen_methods else []
        targets = [(pair, planner) for pair in self.targets for planner in (True, False)]
        return [(pair, False) for pair in seen] + targets

    def held_out(self) -> list[str]:
        """The targets the collection holds out: all but the composite tasks, which it never collects."""
        return [pair for pair in self.targets if pair.split("@")[0] not in COMPOSITE_TASKS]

    def shares_backbone(self, method: str) -> bool:
        """Does ``method`` reuse the ``flap`` run's VQ-VAE (``share_backbone``)?"""
        latent_variant = method == "gcbc" or method.startswith("vib")
        return self.share_backbone and "flap" in self.methods and latent_variant


class Pipeline:
    """Runs stages once each, recording their commands and wall times."""

    def __init__(self, cfg: ReproduceConfig):
        self.cfg, self.root = cfg, Path(cfg.output_dir)
        self.bin = Path(sys.executable).parent
        self.count = 0

    def _prepare(self, name: str) -> Path | None:
        """Number stage ``name``; its cleared, empty folder, or ``None`` when it finished earlier."""
        folder = self.root / "stages" / name
        record = folder / "stage.json"
        self.count += 1
        if record.exists():
            print(
                f"[{self.count}] {name}: done earlier, reused "
                f"({json.loads(record.read_text())['wall_s']:.0f} s)"
            )
            return None
        if folder.exists():
            shutil.rmtree(folder)  # a stage that was killed or failed starts over
        folder.mkdir(parents=True)
        return folder

    def _finish(self, label: str, folder: Path, args: list[str], returncode: int, start: float) -> None:
        """Record a stage that exited (``label``: its number and name): its command, start and wall time, or
        ``RunFailed`` with its log."""
        wall = time.time() - start
        if returncode != 0:
            tail = (folder / "log.txt").read_text()[-2000:]
            raise RunFailed(
                f"stage {label} failed (exit {returncode}) after {wall:.0f} s; its log "
                f"{folder / 'log.txt'} ends with:\n{tail}"
            )
        record = {"command": args, "start": start, "wall_s": wall}
        (folder / "stage.json").write_text(json.dumps(record, indent=1) + "\n")
        print(f"{label}: finished in {wall:.0f} s", flush=True)

    def stage(self, name: str, args: list[str]) -> Path:
        """Run ``args`` (a console script and its flags) as stage ``name`` unless it already finished; the
        stage's folder is passed as ``{dir}`` in the flags."""
        folder = self._prepare(name)
        if folder is None:
            return self.root / "stages" / name
        args = [a.replace("{dir}", str(folder)) for a in args]
        print(f"[{self.count}] {name}: {' '.join(args)}", flush=True)
        start = time.time()
        with open(folder / "log.txt", "wb") as log:
            proc = None
            try:
                with interrupts_deferred():  # a signal while the stage starts acts once it has started
                    proc = subprocess.Popen(
                        [str(self.bin / args[0]), *args[1:]], stdout=subprocess.PIPE, stderr=subprocess.STDOUT
                    )
                # the stage's output goes to its log and, progress bars included, to this run's stderr
                for chunk in iter(lambda: proc.stdout.read1(1 << 16), b""):
                    log.write(chunk)
                    log.flush()
                    sys.stderr.buffer.write(chunk)
                    sys.stderr.flush()
                proc.wait()
            except KeyboardInterrupt:  # Ctrl-C or SIGTERM: stop the stage too, it restarts on --resume=true
                if proc is not None:
                    proc.terminate()
                    proc.wait()
                raise
        self._finish(f"[{self.count}] {name}", folder, args, proc.returncode, start)
        return folder

    def stages_side_by_side(self, jobs: list[tuple[str, list[str]]], at_once: int) -> list[Path]:
        """Run stages ``jobs`` (name, args as for ``stage``) at most ``at_once`` at a time, each on one thread
        (``OMP_NUM_THREADS=1``) with its output in its ``log.txt`` only; returns their folders in order."""
        if at_once <= 1:
            return [self.stage(name, args) for name, args in jobs]
        pending = []
        for name, args in jobs:
            if (folder := self._prepare(name)) is not None:
                pending.append(
                    (f"[{self.count}] {name}", folder, [a.replace("{dir}", str(folder)) for a in args])
                )
        for label, folder, args in pending:
            print(
                f"{label}: {' '.join(args)} (side by side, {at_once} at a time; "
                f"its output: {folder / 'log.txt'})",
                flush=True,
            )

        def finish(i: int, returncode: int, start: float) -> None:
            label, folder, args = pending[i]
            self._finish(label, folder, args, returncode, start)

        # a failed stage, Ctrl-C or SIGTERM stops the others too (--resume=true reruns them)
        run_side_by_side(
            [([str(self.bin / args[0]), *args[1:]], folder / "log.txt") for _, folder, args in pending],
            at_once,
            on_exit=finish,
        )
        return [self.root / "stages" / name for name, _ in jobs]


def _trained_image_size(ckpt: Path) -> int:
    """The side of the images the checkpoint was trained on: the env renders at it (its default is 48 px),
    as the data was, not upscaled from another size."""
    policy = json.loads((ckpt / "config.json").read_text())
    return policy["input_features"][policy["image_key"]]["shape"][-1]


def _eval_args(cfg: ReproduceConfig, ckpt: Path, pair: str, planner: bool) -> list[str]:
    task, camera = pair.split("@")
    return [
        "lerobot-eval",
        f"--policy.path={ckpt}",
        f"--policy.use_planner={str(planner).lower()}",
        "--env.type=flap_metaworld",
        f"--env.task={task}",
        f"--env.camera={camera}",
        f"--env.image_size={_trained_image_size(ckpt)}",
        f"--env.episode_length={cfg.episode_length}",
        f"--eval.n_episodes={cfg.eval_episodes}",
        f"--eval.batch_size={min(cfg.eval_batch_size, cfg.eval_episodes)}",
        f"--eval.use_async_envs={str(cfg.side_by_side() == 1).lower()}",
        f"--seed={EVAL_SEED}",
        "--output_dir={dir}",
    ]


def _success(folder: Path) -> dict:
    overall = json.loads((folder / "eval_info.json").read_text())["overall"]
    return {"success": overall["pc_success"], "episodes": overall["n_episodes"]}


def _selection(finetuned: Path) -> dict:
    """A fine-tuning's choice among candidates (``selection.json``: each one's reward count, the winner), if
    it chose."""
    record = finetuned / SELECTION_FILE
    return {"selection": json.loads(record.read_text())} if record.exists() else {}


def _check_eval_seeds_unused(root: Path, cfg: ReproduceConfig) -> None:
    used = {r["seed"] for r in read_episode_records(root)}
    evaluated = set(range(EVAL_SEED, EVAL_SEED + cfg.eval_episodes))
    if used & evaluated:
        raise UsageError(
            f"--eval_episodes={cfg.eval_episodes}: the evaluation seeds {sorted(used & evaluated)[:5]} "
            f"were used by the collection at {root}; collect with other seeds or evaluate fewer episodes"
        )


def latent_stage_args(ckpt: Path) -> list[str]:
    """``lerobot-train`` flags that reuse checkpoint ``ckpt``'s trained VQ-VAE and run as many latent steps
    as it did (``--steps`` counts from the start of a run, the backbone stage included)."""
    train = json.loads((ckpt / "train_config.json").read_text())
    latent_steps = train["steps"] - train["policy"]["backbone"]["steps"]
    return [
        "--policy.backbone.steps=0",
        f"--policy.backbone.init_from={ckpt}",
        f"--steps={latent_steps}",
        f"--save_freq={latent_steps}",
    ]


def train_command(
    cfg: ReproduceConfig, method: str, seed: int, data: Path, backbone_from: Path | None = None
) -> list[str]:
    """The ``lerobot-train`` command that pre-trains ``method`` (its output folder is the stage's
    ``{dir}``); ``backbone_from``: a checkpoint whose VQ-VAE it reuses (``latent_stage_args``)."""
    args = [
        "lerobot-train",
        "--policy.type=flap",
        f"--dataset.repo_id={cfg.repo_id}",
        f"--dataset.root={data}",
        "--output_dir={dir}/run",
        "--policy.push_to_hub=false",
        f"--seed={seed}",
        *cfg.train_args,
        *(latent_stage_args(backbone_from) if backbone_from is not None else []),
    ]
    if method == "gcbc":
        args.append("--policy.iql.awr_beta=1e6")  # exp(A / beta) = 1 for every sample: goal-conditioned BC
    elif method == "target_data":
        camera = cfg.targets[0].split("@")[1]  # every target's (ReproduceConfig checks)
        episodes = select_episodes(data, camera=camera)
        if not episodes:
            raise UsageError(
                f"--methods=[...,target_data,...]: the data at {data} holds no episode of the target "
                f"scene (camera {camera}); drop the method or collect that scene"
            )
        args.append(f"--dataset.episodes=[{','.join(map(str, episodes))}]")
    elif method.startswith("vib"):
        args.append(f"--policy.encoder.vib_alpha={method[3:]}")
    return args


def finetune_command(
    cfg: ReproduceConfig,
    ckpt: Path,
    target: str,
    planner: bool,
    seed: int,
    data: Path,
    candidates: Sequence[Path] = (),
) -> list[str]:
    """``lerobot-flap-finetune`` of checkpoint ``ckpt`` on the ``target`` pair, with the planner on (FLAP) or
    off (Model-Free, with ``model_free_finetune_args`` too); ``candidates``: more checkpoints it chooses
    among."""
    task, camera = target.split("@")
    return [
        "lerobot-flap-finetune",
        f"--policy.path={ckpt}",
        f"--policy.use_planner={str(planner).lower()}",
        f"--dataset.repo_id={cfg.repo_id}",
        f"--dataset.root={data}",
        "--env.type=flap_metaworld",
        f"--env.task={task}",
        f"--env.camera={camera}",
        f"--env.image_size={_trained_image_size(ckpt)}",
        f"--env.episode_length={cfg.episode_length}",
        f"--seed={seed}",
        "--output_dir={dir}",
        "--policy.push_to_hub=false",
        *([f"--candidates=[{','.join(map(str, candidates))}]"] if candidates else []),
        *cfg.finetune_args,
        *([] if planner else cfg.model_free_finetune_args),
    ]


def run(cfg: ReproduceConfig) -> dict:
    """The whole pipeline; returns the results (also written as results.json / results.md / figures)."""
    root = Path(cfg.output_dir)
    earlier = root / PLAN_FILE
    if cfg.resume:
        check(
            earlier.exists(),
            "resume",
            "true",
            f"there is no earlier run in --output_dir={root} to resume; drop --resume to start one",
        )
        # runs saved before these fields existed had their defaults, and one target
        saved = {"model_free_finetune_args": [], "candidates": 1, **json.loads(earlier.read_text())}
        if "target" in saved:
            saved["targets"] = [saved.pop("target")]
        check_same_plan(saved, cfg.plan(), f"the run in {root}", "pick a new --output_dir")
    else:
        check(
            not root.exists() or not any(root.iterdir()),
            "output_dir",
            root,
            "holds an earlier run: pass --resume=true to continue it, or pick a new --output_dir",
        )
    root.mkdir(parents=True, exist_ok=True)
    earlier.write_text(json.dumps(cfg.plan(), indent=2) + "\n")
    pipe = Pipeline(cfg)
    if cfg.data_root is None:
        holdout = json.loads(Path(cfg.collect_config).read_text()).get("holdout", [])
        holdout = sorted({*holdout, *cfg.held_out()})
        data = (
            pipe.stage(
                "collect",
                [
                    "lerobot-flap-collect",
                    f"--config_path={cfg.collect_config}",
                    f"--repo_id={cfg.repo_id}",
                    "--root={dir}/data",
                    f"--holdout=[{','.join(holdout)}]",
                    *cfg.collect_args,
                ],
            )
            / "data"
        )
    else:
        data = Path(cfg.data_root)
    _check_eval_seeds_unused(data, cfg)
    results: dict = {
        "targets": cfg.targets,
        "seen": cfg.seen,
        "episodes_per_cell": cfg.eval_episodes,
        "runs": [],
    }

    def evaluate(name: str, ckpt: Path, method: str, seed: int, phase: str) -> None:
        cells = cfg.evaluations(method)
        jobs = [
            (f"eval/{name}/{pair}/planner_{str(planner).lower()}", _eval_args(cfg, ckpt, pair, planner))
            for pair, planner in cells
        ]
        for (pair, planner), folder in zip(
            cells, pipe.stages_side_by_side(jobs, cfg.side_by_side()), strict=True
        ):
            results["runs"].append(
                {
                    "method": method,
                    "seed": seed,
                    "phase": phase,
                    "pair": pair,
                    "planner": planner,
                    "target": pair in cfg.targets,
                    **_success(folder),
                }
            )

    def finetune_on(target: str, seed: int, ckpt: Path, candidates: list[Path]) -> None:
        tunings = {"flap": True, "model_free": False}  # FLAP explores with the planner; Model-Free without
        tuned = {
            name: pipe.stage(
                f"finetune/{name}/seed{seed}/{target}",
                finetune_command(cfg, ckpt, target, planner, seed, data, candidates),
            )
            for name, planner in tunings.items()
        }
        # FLAP's fine-tuned checkpoint is evaluated with the planner and without it (pi aimed at the goal
        # image alone, as the released code evaluates FLAP's fine-tuning); Model-Free's without. Side by side.
        cells = [("flap", True), ("flap", False), ("model_free", False)]
        # a cell acting as its fine-tuning explored is eval/finetuned_<method>; FLAP's other one, _planner_off
        names = [f"finetuned_{m}" + ("" if p == tunings[m] else "_planner_off") for m, p in cells]
        jobs = [
            (f"eval/{stage}/seed{seed}/{target}", _eval_args(cfg, tuned[m] / LAST_CHECKPOINT, target, p))
            for stage, (m, p) in zip(names, cells, strict=True)
        ]
        folders = pipe.stages_side_by_side(jobs, cfg.side_by_side())
        for (name, planner), folder in zip(cells, folders, strict=True):
            ft = tuned[name]
            row = {
                "method": name,
                "seed": seed,
                "phase": "finetuned",
                "pair": target,
                "planner": planner,
                "target": True,
                **_success(folder),
            }
            if planner == tunings[name]:  # the run's record, once: on the cell acting as it explored
                row |= {"curve": json.loads((ft / "finetune_log.json").read_text())} | _selection(ft)
            results["runs"].append(row)

    def checkpoint(method: str, seed: int) -> Path:
        return root / "stages" / "train" / method / f"seed{seed}" / "run" / LAST_CHECKPOINT

    for seed in cfg.seeds:
        for method in cfg.all_methods():
            backbone_from = checkpoint("flap", seed) if cfg.shares_backbone(method) else None
            pipe.stage(f"train/{method}/seed{seed}", train_command(cfg, method, seed, data, backbone_from))
            ckpt = checkpoint(method, seed)
            evaluate(f"{method}/seed{seed}", ckpt, method, seed, "pretrained")
            if method != "flap" or not cfg.finetune:
                continue
            candidates = []
            for i in range(1, cfg.candidates):  # the latent stage again on the flap run's VQ-VAE
                name = f"train/flap/seed{seed}/candidate{i}"
                pipe.stage(name, train_command(cfg, "flap", seed + 10000 * (i - 1), data, backbone_from=ckpt))
                candidates.append(root / "stages" / name / "run" / LAST_CHECKPOINT)
            for target in cfg.targets:
                finetune_on(target, seed, ckpt, candidates)
    records = {
        str(p.parent.relative_to(root / "stages")): json.loads(p.read_text())
        for p in sorted((root / "stages").rglob("stage.json"))
    }
    results["compute"] = {name: record["wall_s"] for name, record in records.items()}
    results["compute_total_s"] = wall_time_in_all(list(records.values()))
    results["train_split"] = {
        name: split
        for name, wall in results["compute"].items()
        if name.startswith("train/") and (split := training_split(root / "stages" / name / "log.txt", wall))
    }
    write_results(results, root)
    return results


def wall_time_in_all(records: list[dict]) -> float:
    """The wall time the stages took together (``stage.json`` records): the union of their [start, start +
    wall_s] spans, so stages run side by side count once (a record without a start counts whole)."""
    total, end = 0.0, float("-inf")
    spans = sorted((r["start"], r["start"] + r["wall_s"]) for r in records if "start" in r)
    for a, b in spans:
        total += max(0.0, b - max(a, end))
        end = max(end, b)
    return total + sum(r["wall_s"] for r in records if "start" not in r)


TIMING = re.compile(r"FLAP timing: backbone stage ([\d.]+) s, feature cache ([\d.]+) s")


def training_split(log: Path, wall_s: float) -> dict | None:
    """A ``lerobot-train`` stage's wall time split into the backbone stage, the feature cache and the rest
    (the latent stage, with start-up and checkpointing), from FLAP's timing line in its log."""
    found = TIMING.search(log.read_text(errors="ignore")) if log.exists() else None
    if found is None:
        return None
    backbone, cache = float(found.group(1)), float(found.group(2))
    return {"backbone_s": backbone, "cache_s": cache, "latent_and_rest_s": wall_s - backbone - cache}


def summarize(results: dict) -> list[dict]:
    """One row per (method, phase, cell): mean and spread of success over seeds. A (method, phase)'s rows
    come together: its seen pairs, their mean, then its targets."""
    cells: dict[tuple, list[dict]] = {}
    groups: dict[tuple, int] = {}  # (method, phase) in the order they first ran
    for r in results["runs"]:
        group = (r["method"], r["phase"])
        groups.setdefault(group, len(groups))
        cell = f"{r['pair']} planner {'on' if r['planner'] else 'off'}" + (" (target)" if r["target"] else "")
        cells.setdefault((*group, cell), []).append(r)
        if not r["target"]:
            cells.setdefault((*group, "seen pairs, mean"), []).append(r)

    def order(key: tuple) -> tuple[int, int]:  # the group's first run; then seen pairs, their mean, targets
        kind = 1 if key[2] == "seen pairs, mean" else 2 * cells[key][0]["target"]
        return groups[key[:2]], kind

    rows = []
    for method, phase, cell in sorted(cells, key=order):
        runs = cells[(method, phase, cell)]
        by_seed: dict[int, list[float]] = {}
        for r in runs:
            by_seed.setdefault(r["seed"], []).append(r["success"])
        per_seed = [statistics.mean(v) for v in by_seed.values()]
        rows.append(
            {
                "method": method,
                "phase": phase,
                "cell": cell,
                "mean": statistics.mean(per_seed),
                "std": statistics.pstdev(per_seed),
                "seeds": len(per_seed),
                "episodes": sum(r["episodes"] for r in runs) // len(per_seed),
            }
        )
    return rows


def write_results(results: dict, root: Path) -> None:
    rows = summarize(results)
    results["table"] = rows
    (root / "results.json").write_text(json.dumps(results, indent=1) + "\n")
    lines = [
        f"# FLAP reproduction: targets {', '.join(results['targets'])}",
        "",
        f"Success rates (%) from `lerobot-eval`, {results['episodes_per_cell']} episodes per pair and seed; "
        "mean ± std over seeds. No target is in the data (a collected pair is held out of the collection, a "
        "composite task is never collected). Seen pairs are evaluated with the planner off.",
        "",
        "| method | phase | cell | success | seeds | episodes per seed |",
        "|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {r['method']} | {r['phase']} | {r['cell']} | {r['mean']:.1f} ± {r['std']:.1f} | {r['seeds']} | "
        f"{r['episodes']} |"
        for r in rows
    ]
    total = results["compute_total_s"]
    lines += [
        "",
        f"Compute: {total / 60:.1f} min of wall time in all on this machine (stages that ran side by side "
        "count once); per stage in results.json.",
        *[
            f"- {name}: backbone stage {t['backbone_s'] / 60:.1f} min, feature cache {t['cache_s']:.0f} s, "
            f"latent stage and the rest {t['latent_and_rest_s'] / 60:.1f} min"
            for name, t in results.get("train_split", {}).items()
        ],
        "",
    ]
    (root / "results.md").write_text("\n".join(lines))
    curves: dict[str, dict[str, list]] = {}
    for r in results["runs"]:
        if "curve" in r:
            curves.setdefault(r["pair"], {}).setdefault(r["method"], []).append(r["curve"])
    if curves:
        plot_finetune_comparison(curves, root / "finetune_success.png")


def plot_finetune_comparison(curves: dict[str, dict[str, list[list[dict]]]], path: Path) -> None:
    """Online success against episodes, one panel per target (``curves[target][method]``: each seed's
    ``finetune_log``) and one line per method, mean over seeds with the shaded std (paper Fig. 4/5)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(1, len(curves), figsize=(5 * len(curves), 4), squeeze=False, sharey=True)
    for ax, (target, methods) in zip(axes[0], curves.items(), strict=True):
        for method, runs in methods.items():
            n = min(len(r) for r in runs)
            x = [row["online_episodes"] for row in runs[0][:n]]
            rates = np.array([[row["success_rate"] * 100 for row in r[:n]] for r in runs])
            mean, std = rates.mean(0), rates.std(0)
            label = {"flap": "FLAP", "model_free": "Model-Free"}.get(method, method)
            ax.plot(x, mean, "-o", ms=3, label=label)
            ax.fill_between(x, mean - std, mean + std, alpha=0.2)
        ax.set(xlabel="online episodes", ylim=(-2, 102), title=f"fine-tuning on {target}")
        ax.legend()
    axes[0][0].set_ylabel("success rate (%)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
