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
