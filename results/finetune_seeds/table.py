"""The table of results/finetune_seeds/arm.sh's output (OUT): each fine-tuning's exploring episodes solved,
its in-run evaluations, and the lerobot-eval cells; mean and std over the fine-tuning seeds an arm ran.
With DIAG (diag.sh's OUT), its two checkpoints' cells too.
Usage: .venv/bin/python results/finetune_seeds/table.py OUT [DIAG] > results/finetune_seeds/cells.json"""

import json
import statistics
import sys
from pathlib import Path

out = Path(sys.argv[1])
cells = {}
for info in sorted(out.glob("*/eval_info.json")):
    cells[info.parent.name] = json.loads(info.read_text())["overall"]["pc_success"]
if len(sys.argv) > 2:
    for info in sorted(Path(sys.argv[2]).glob("eval_*/eval_info.json")):
        step = info.parent.name.removeprefix("eval_")
        cells[f"diag_mf_seed1000_checkpoint{step}_planner_off"] = json.loads(info.read_text())["overall"][
            "pc_success"
        ]
runs = {}
for log in sorted(out.glob("*/finetune_log.json")):
    if not (log.parent / "checkpoints" / "last").exists():  # still running
        continue
    rows = json.loads(log.read_text())
    episodes = [json.loads(line) for line in (log.parent / "online_episodes.jsonl").read_text().splitlines()]
    runs[log.parent.name] = {
        "online_solved": sum(e["success"] for e in episodes),
        "online_episodes": len(episodes),
        "in_run": [(r["online_episodes"], r["success_rate"]) for r in rows],
    }
print(json.dumps({"cells": cells, "runs": runs}, indent=1))
arms = sorted({name.rsplit("_seed", 1)[0] for name in runs}, key=lambda a: (a.startswith("candidate0"), a))
for arm in arms:
    seeds = sorted(int(name.rsplit("_seed", 1)[1]) for name in runs if name.rsplit("_seed", 1)[0] == arm)
    for cell in ("planner_on", "planner_off"):
        rates = {s: cells.get(f"{arm}_seed{s}_{cell}") for s in seeds}
        if all(r is None for r in rates.values()):
            continue
        solved = [runs.get(f"{arm}_seed{s}", {}).get("online_solved") for s in rates]
        done = [r for r in rates.values() if r is not None]
        mean = f"{statistics.mean(done):.1f} ± {statistics.pstdev(done):.1f}"
        shown = " / ".join("-" if r is None else f"{r:.0f}" for r in rates.values())
        print(f"| {arm} | {cell} | {shown} | {mean} | {solved} |", file=sys.stderr)
