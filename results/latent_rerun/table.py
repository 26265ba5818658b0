"""The study's tables from its lerobot-eval folders.

python table.py --original STAGES --sweep DIR --rerun constant=DIR --rerun cosine=DIR [--json OUT]
STAGES: the reproduce run's stages folder (its test cells); the sweep's K=4 cells are the original
checkpoints' validation cells.
"""

import argparse
import json
import re
from pathlib import Path

SPLITS = {"800000000": "validation", "900000000": "test"}


def success(info: Path) -> float:
    return json.loads(info.read_text())["overall"]["pc_success"]


def row(name: str, cells: dict[int, float], seeds: list[int]) -> str:
    shown = " | ".join(f"{cells[s]:g}%" if s in cells else "-" for s in seeds)
    mean = f"**{sum(cells.values()) / len(cells):.1f}%**" if len(cells) == len(seeds) else "-"
    return f"| {name} | {shown} | {mean} |"


parser = argparse.ArgumentParser()
parser.add_argument("--original", type=Path, required=True)
parser.add_argument("--sweep", type=Path, required=True)
parser.add_argument("--rerun", action="append", default=[], help="SCHEDULE=DIR")
parser.add_argument("--json", type=Path)
args = parser.parse_args()

cells: dict[str, dict[str, dict[int, float]]] = {}  # arm -> split -> seed -> success
for info in args.original.glob("eval/flap/seed*/drawer-open-v3@corner3/planner_true/eval_info.json"):
    seed = int(info.parts[-4].removeprefix("seed"))
    cells.setdefault("original", {}).setdefault("test", {})[seed] = success(info)
for info in sorted(args.sweep.glob("s*_k*/eval_info.json")):
    seed, k = map(int, re.fullmatch(r"s(\d+)_k(\d+)", info.parent.name).groups())
    arm = "original" if k == 4 else f"original, K={k}"
    cells.setdefault(arm, {}).setdefault("validation", {})[seed] = success(info)
for spec in args.rerun:
    schedule, folder = spec.split("=", 1)
    for info in sorted(Path(folder).glob("eval/seed*_*/eval_info.json")):
        seed, split, off = re.fullmatch(r"seed(\d+)_(\d+)(_planner_off)?", info.parent.name).groups()
        arm = f"rerun, {schedule}" + (", planner off (Model-Free)" if off else "")
        cells.setdefault(arm, {}).setdefault(SPLITS[split], {})[int(seed)] = success(info)

seeds = sorted({s for arm in cells.values() for split in arm.values() for s in split})
for split in ("validation", "test"):
    print(f"\n| {split} episodes | {' | '.join(f'training seed {s}' for s in seeds)} | mean |")
    print("|---|" + "---|" * (len(seeds) + 1))
    for arm, by_split in cells.items():
        if split in by_split:
            print(row(arm, by_split[split], seeds))
if args.json:
    args.json.write_text(json.dumps(cells, indent=1, sort_keys=True) + "\n")
