"""Choosing the checkpoint to fine-tune among ``--candidates`` by its first exploring episodes.

Each candidate's selection run is a fine-tuning run of ``select_episodes`` episodes in
``<output_dir>/candidates/<k>``, all on the same seeds. The pick (``selection.json``) is the candidate whose
online reward toward the goal image fired in most of them: the reward FLAP itself fine-tunes on, not the env's
success. The winner's run then goes on in ``<output_dir>``, from its selection run's checkpoint, as a resumed
run would: its episodes, replay buffer, updates and random state are kept, so it ends where the winner's own
uninterrupted run of the remaining budget would.
"""

import copy
import json
import shutil
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

from .config import SELECTION_FILE, FinetuneConfig, check_compatible
from .plots import read_episodes


def score(episodes: list[dict]) -> tuple[int, float]:
    """A candidate's standing: in how many of its exploring episodes the reward toward the goal fired, then
    their mean ``max_goal_cosine`` (how near the goal image they came)."""
    fired = sum(e["reward_fired"] for e in episodes)
    return fired, sum(e["max_goal_cosine"] for e in episodes) / len(episodes)


def pick(scores: list[tuple[int, float]]) -> int:
    """The best score's candidate (the earlier one of equal scores)."""
    return max(range(len(scores)), key=lambda k: (*scores[k], -k))


class Selection:
    """The candidates of one run: their selection runs' configs (``pending``, those left to run) and the
    winner's run (``winner``). Every candidate is checked against the env and the dataset on creation, before
    any episode."""

    def __init__(self, cfg: FinetuneConfig):
        self.cfg, self.out = cfg, Path(cfg.output_dir)
        self.plan = cfg.selection_plan()  # a resumed run's was checked against the earlier one's (validate)
        self.paths = [str(cfg.policy.pretrained_path), *cfg.candidates]
        meta = LeRobotDatasetMetadata(cfg.dataset.repo_id, root=cfg.dataset.root)
        self.runs = []
        for k in range(len(self.paths)):
            run = copy.copy(cfg)
            run.policy = cfg.candidate_policy(k)
            cfg.check_policy(run.policy)
            check_compatible(run.policy, cfg.env, meta)
            run.candidates, run.resume = [], False
            run.online_episodes = run.save_every = cfg.select_episodes
            run.output_dir = self.out / "candidates" / str(k)
            run.job_name = f"{cfg.job_name}_candidate{k}"
            run.wandb = replace(cfg.wandb, enable=False)  # the winner's run logs
            self.runs.append(run)
        self._write({})

    def _write(self, result: dict) -> None:
        self.out.mkdir(parents=True, exist_ok=True)
        (self.out / SELECTION_FILE).write_text(json.dumps({"plan": self.plan, **result}, indent=1) + "\n")

    def pending(self) -> Iterator[FinetuneConfig]:
        """The selection runs still to make, one at a time; one that was killed before its checkpoint starts
        over."""
        for k, run in enumerate(self.runs):
            if (run.output_dir / "checkpoints" / "last").exists():
                continue
            shutil.rmtree(run.output_dir, ignore_errors=True)
            print(
                f"candidate {k} of {len(self.runs)}: {run.policy.pretrained_path}, its first "
                f"{run.online_episodes} exploring episodes in {run.output_dir}",
                flush=True,
            )
            yield run

    def winner(self) -> FinetuneConfig:
        """Score the finished selection runs, record the pick in ``selection.json`` and return the config that
        goes on with the winner in ``output_dir`` (its selection run's checkpoints copied there once)."""
        records = [read_episodes(run.output_dir) for run in self.runs]
        scores = [score(r) for r in records]
        k = pick(scores)
        rest = self.cfg.online_episodes - (len(self.runs) - 1) * self.cfg.select_episodes
        rows = [
            {
                "path": path,
                "reward_fired": fired,
                "episodes": len(r),
                "mean_max_goal_cosine": round(closeness, 4),
            }
            for path, r, (fired, closeness) in zip(self.paths, records, scores, strict=True)
        ]
        self._write({"candidates": rows, "winner": k, "winner_episodes": rest})
        for i, row in enumerate(rows):
            chosen = " <- fine-tuned on" if i == k else ""
            print(
                f"candidate {i}: the reward fired in {row['reward_fired']} of {row['episodes']} exploring "
                f"episodes (mean max cos to the goal {row['mean_max_goal_cosine']}){chosen}"
            )
        checkpoints = self.out / "checkpoints"
        if not checkpoints.exists():  # copied whole or not at all: a killed copy is made again
            partial = self.out / "checkpoints.partial"
            shutil.rmtree(partial, ignore_errors=True)
            shutil.copytree(self.runs[k].output_dir / "checkpoints", partial, symlinks=True)
            partial.rename(checkpoints)
        run = copy.copy(self.runs[k])
        run.output_dir, run.resume, run.online_episodes = self.out, True, rest
        run.save_every, run.job_name, run.wandb = self.cfg.save_every, self.cfg.job_name, self.cfg.wandb
        return run
