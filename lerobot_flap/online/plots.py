"""The fine-tuning log and its figures: ``finetune_log.csv`` / ``.json``, ``online_episodes.jsonl`` and its
reward check, and the success curve(s)."""

import csv
import json
import logging
from pathlib import Path

import numpy as np


def write_log(rows: list[dict], output_dir: Path) -> None:
    """``finetune_log.csv`` / ``.json`` and the success curve ``success_curve.png``. The CSV's columns are
    every row's keys (the first row, before any update, has no update statistics: those cells are empty)."""
    if not rows:
        return
    columns = list(dict.fromkeys(key for row in rows for key in row))
    with open(output_dir / "finetune_log.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, restval="")
        writer.writeheader()
        writer.writerows(rows)
    (output_dir / "finetune_log.json").write_text(json.dumps(rows, indent=1))
    plot_curves([rows], output_dir / "success_curve.png", labels=[output_dir.name])


def write_episodes(episodes: list[dict], output_dir: Path) -> None:
    """``online_episodes.jsonl``: one line per exploring episode (``FineTuner.online_episodes``)."""
    lines = "".join(json.dumps(episode) + "\n" for episode in episodes)
    (output_dir / "online_episodes.jsonl").write_text(lines)


def read_episodes(output_dir: Path) -> list[dict]:
    """A run's ``online_episodes.jsonl`` (``write_episodes``)."""
    return [json.loads(line) for line in (output_dir / "online_episodes.jsonl").open()]


def reward_counts(episodes: list[dict]) -> dict[str, tuple[int, int]]:
    """``{"solved": (fired, n), "failed": (fired, n)}``: of the n solved (failed) exploring episodes, in how
    many the reward toward the goal image fired."""
    groups = {
        "solved": [e for e in episodes if e["success"]],
        "failed": [e for e in episodes if not e["success"]],
    }
    return {kind: (sum(e["reward_fired"] for e in group), len(group)) for kind, group in groups.items()}


def reward_check(episodes: list[dict]) -> dict[str, float]:
    """Does the online reward see the task's success? The share of the solved and of the failed exploring
    episodes so far in which the reward toward the goal image fired (``reward/fired_solved``,
    ``reward/fired_failed``; a key is left out until an episode of its kind exists). Fine-tuning can only
    learn the task where the first is well above the second."""
    return {
        f"reward/fired_{kind}": round(fired / n, 4)
        for kind, (fired, n) in reward_counts(episodes).items()
        if n
    }


def reward_warning(episodes: list[dict]) -> str | None:
    """What is wrong with the reward toward the goal image, judged on the solved and the failed exploring
    episodes (``None`` until both exist, or when it fires more often in the solved ones). Either it never
    fired, so every online sample whose goal is the commanded one gets -1, or it fires in failed episodes as
    often as in solved ones, so those samples reward failure as much as success. Either way only the
    hindsight goals (later frames of the same episode) carry what the online data can teach. When every
    solved episode came closer to its goal (``max_goal_cosine``) than any failed one, the warning names a
    ``--reward_threshold`` between the two."""
    counts = reward_counts(episodes)
    (fired_solved, solved), (fired_failed, failed) = counts["solved"], counts["failed"]
    if not solved or not failed:
        return None
    if fired_solved == fired_failed == 0:
        problem = (
            "the reward toward the goal image never fired: no exploring episode came within "
            "--reward_threshold of the goal (max_goal_cosine in online_episodes.jsonl says how close each "
            "came), so the online samples whose goal is the commanded one all get -1"
        )
    elif fired_failed / failed >= fired_solved / solved:
        problem = (
            "the reward toward the goal image fires in failed exploring episodes as often as in solved ones: "
            "it does not single out this task's success, so the online samples whose goal is the commanded "
            "one reward failure as much as success"
        )
    else:
        return None
    closest_solved = min(e["max_goal_cosine"] for e in episodes if e["success"])
    closest_failed = max(e["max_goal_cosine"] for e in episodes if not e["success"])
    if closest_solved > closest_failed:
        problem += (
            f"; every solved episode came closer to its goal than any failed one (cos {closest_solved:.3f} "
            f"against {closest_failed:.3f}): --reward_threshold={(closest_solved + closest_failed) / 2:.3f} "
            "would tell them apart"
        )
    return problem + " (README, 'Online fine-tuning')"


def plot_curves(runs: list[list[dict]], path: Path, labels: list[str] | None = None) -> None:
    """Success rate against online episodes; with several runs, their mean and the shaded std (paper Fig.
    4)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    episodes = [r["online_episodes"] for r in runs[0]]
    n = min(len(r) for r in runs)
    rates = np.array([[row["success_rate"] for row in r[:n]] for r in runs]) * 100
    mean = rates.mean(0)
    ax.plot(
        episodes[:n],
        mean,
        "-o",
        ms=3,
        label=labels[0] if labels and len(runs) == 1 else f"mean of {len(runs)} runs",
    )
    if len(runs) > 1:
        std = rates.std(0)
        ax.fill_between(episodes[:n], mean - std, mean + std, alpha=0.25)
    ax.set(
        xlabel="online episodes", ylabel="success rate (%)", ylim=(-2, 102), title="FLAP online fine-tuning"
    )
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    logging.info(f"wrote {path}")
