"""The table of ``run.sh``'s cells: pi's moving average against pi itself on one pre-training, and the two
fine-tunings (the average acting). Usage: python results/actor_ema/table.py WORK [--seed 1000] [--json OUT]

pi's cells come from ``WORK/raw`` (run.sh's second step), or with ``--pi_run RUN`` from a
``lerobot-flap-reproduce`` run of the same recipe and seed without the average, once every weight but the
average's is checked equal in the two checkpoints (the average leaves pi's training unchanged)."""

import argparse
import json
from pathlib import Path

from safetensors.torch import load_file

PAIRS = [
    ("drawer-open-v3@corner3", "true"),
    ("drawer-open-v3@corner3", "false"),
    ("drawer-open-v3@corner", "false"),
    ("drawer-close-v3@corner", "false"),
    ("button-press-v3@corner", "false"),
    ("push-v3@corner", "false"),
    ("reach-v3@corner", "false"),
    ("drawer-close-v3@corner3", "false"),
]


def cell(path: Path) -> dict | None:
    info = path / "eval_info.json"
    if not info.exists():
        return None
    overall = json.loads(info.read_text())["overall"]
    return {"success": overall["pc_success"], "max_reward": round(overall["avg_max_reward"], 2)}


def checkpoint(run: Path, seed: str) -> Path:
    return run / "stages" / "train" / "flap" / seed / "run" / "checkpoints" / "last" / "pretrained_model"


def check_same_pi(run: Path, pi_run: Path, seed: str) -> None:
    """Every weight of pi_run's checkpoint is equal in run's (which adds the average's)."""
    ours = load_file(checkpoint(run, seed) / "model.safetensors")
    theirs = load_file(checkpoint(pi_run, seed) / "model.safetensors")
    differ = [k for k, v in theirs.items() if k not in ours or not ours[k].equal(v)]
    if differ:
        raise SystemExit(f"{pi_run} is not the same pre-training as {run}: {len(differ)} weights differ")


def fmt(c: dict | None) -> str:
    return "-" if c is None else f"{c['success']:.0f}% ({c['max_reward']:.2f})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("work", type=Path)
    parser.add_argument("--seed", type=int, default=1000, help="run.sh's SEED")
    parser.add_argument("--pi_run", type=Path, help="pi's cells from this run (see above)")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    stages = args.work / "run" / "stages" / "eval"
    seed = f"seed{args.seed}"
    pi_cells = args.work / "raw"
    if args.pi_run:
        check_same_pi(args.work / "run", args.pi_run, seed)
        pi_cells = args.pi_run / "stages" / "eval" / "flap" / seed
    rows = []
    for pair, planner in PAIRS:
        rows.append(
            {
                "pair": pair,
                "planner": planner == "true",
                "average": cell(stages / "flap" / seed / pair / f"planner_{planner}"),
                "pi": cell(pi_cells / pair / f"planner_{planner}"),
            }
        )
    tuned = {
        name: cell(stages / f"finetuned_{name}" / seed / "drawer-open-v3@corner3")
        for name in ("flap", "model_free")
    }
    print("| cell | pi's average acts (actor_ema 0.999) | pi acts (`--policy.iql.actor_ema=0`) |")
    print("|---|---|---|")
    for row in rows:
        label = f"{row['pair']}, planner {'on' if row['planner'] else 'off'}"
        print(f"| {label} | {fmt(row['average'])} | {fmt(row['pi'])} |")
    seen = [r for r in rows if r["pair"] != "drawer-open-v3@corner3"]
    for key in ("average", "pi"):
        values = [r[key]["success"] for r in seen if r[key] is not None]
        if len(values) == len(seen):
            print(f"seen mean, {key}: {sum(values) / len(values):.1f}%")
    if any(tuned.values()):
        flap, model_free = fmt(tuned["flap"]), fmt(tuned["model_free"])
        print(f"after 50 fine-tuning episodes: FLAP {flap}, Model-Free {model_free}")
    if args.json:
        args.json.write_text(json.dumps({"cells": rows, "finetuned": tuned}, indent=1) + "\n")


if __name__ == "__main__":
    main()
