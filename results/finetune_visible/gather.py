"""Collects run.sh's cells into one JSON: every `lerobot-eval` success rate, every fine-tuning run's log rows
(in-run success, online successes, how often the online reward fired) and wall times.

    python results/finetune_visible/gather.py WORK results/finetune_visible/results.json
"""

import json
import sys
from pathlib import Path


def seconds(path: Path) -> float | None:
    return float(path.read_text().split()[0]) if path.exists() else None


def main() -> None:
    work, dest = Path(sys.argv[1]), Path(sys.argv[2])
    cells = {
        info.parent.name: {
            "pc_success": json.loads(info.read_text())["overall"]["pc_success"],
            "wall_s": seconds(work / f"eval_{info.parent.name}_time.txt"),
        }
        for info in sorted(work.glob("eval/*/eval_info.json"))
    }
    runs = {}
    for log in sorted(work.glob("ft/*/finetune_log.json")):
        rows = json.loads(log.read_text())
        keep = ("online_episodes", "online_successes", "success_rate", "reward/reached_online")
        runs[log.parent.name] = {
            "rows": [{k: row[k] for k in keep if k in row} for row in rows],
            "wall_s": seconds(work / f"ft_{log.parent.name}_time.txt"),
        }
    dest.write_text(json.dumps({"cells": cells, "finetune": runs}, indent=1) + "\n")
    for name, cell in cells.items():
        print(f"{name}: {cell['pc_success']:.0f}%")


if __name__ == "__main__":
    main()
