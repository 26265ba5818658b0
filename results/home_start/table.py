"""The per-seed table of results/home_start/README.md, from each run's results.json (and session 54's seed
1000 with the box only, results/push_puck_miss/host_rerun_pretrained.json). Run from the repository root:
    python3 results/home_start/table.py"""

import json
from pathlib import Path

HERE = Path("results/home_start")
SEEN = [
    f"tabletop-{b}@corner/planner_false"
    for b in ("drawer-open", "drawer-close", "push-puck", "push-block", "reach")
]
TASKS = [f"flap-task-{t}@corner/planner_{p}" for t in "ac" for p in ("true", "false")]
HEADER = ["drawer-open", "drawer-close", "push-puck", "push-block", "reach", "mean of five"]
HEADER += ["Task A, planner on", "off", "Task C, planner on", "off"]


def runs(path: Path) -> dict[int, dict[str, float]]:
    """seed -> cell -> success (%) of one lerobot-flap-reproduce run's results.json."""
    out: dict[int, dict[str, float]] = {}
    for r in json.loads(path.read_text())["runs"]:
        out.setdefault(r["seed"], {})[f"{r['pair']}/planner_{str(r['planner']).lower()}"] = r["success"]
    return out


def row(cells: dict[str, float]) -> list[float | None]:
    seen = [cells[c] for c in SEEN]
    return [*seen, sum(seen) / len(seen), *(cells.get(c) for c in TASKS)]


def fmt(values: list[float | None], digits: int = 0) -> str:
    return " | ".join("-" if v is None else f"{v:.{digits}f}" for v in values)


box = runs(HERE / "box_only" / "results.json")
session54 = json.loads(Path("results/push_puck_miss/host_rerun_pretrained.json").read_text())
box[1000] = {cell: v["pc_success"] for cell, v in session54.items()}
home = runs(HERE / "home_half" / "results.json")
print("| collection | training seed | " + " | ".join(HEADER) + " |")
print("|---" * (len(HEADER) + 2) + "|")
for label, table in (("box only", box), ("half the episodes at home", home)):
    rows = [row(table[seed]) for seed in sorted(table)]
    for seed, values in zip(sorted(table), rows, strict=True):
        print(f"| {label} | {seed} | {fmt(values)} |")
    mean = [None if None in col else sum(col) / len(col) for col in zip(*rows, strict=True)]
    print(f"| **{label}, mean of {len(rows)} seeds** | | {fmt(mean, 1)} |")
