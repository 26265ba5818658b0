"""The sweep's table from its lerobot-eval folders: python table.py DIR [--json OUT]."""

import json
import re
import sys
from collections import defaultdict
from pathlib import Path

root = Path(sys.argv[1])
cells = defaultdict(dict)  # (timeout, split) -> seed -> success
for info in sorted(root.glob("s*_t*/eval_info.json")):
    seed, timeout, tag = re.fullmatch(r"s(\d+)_t(\d+)(_test)?", info.parent.name).groups()
    split = "test (900000000..)" if tag else "validation (800000000..)"
    cells[(int(timeout), split)][int(seed)] = json.loads(info.read_text())["overall"]["pc_success"]
seeds = sorted({s for row in cells.values() for s in row})
print(f"| planner.timeout | episodes' seeds | {' | '.join(f'training seed {s}' for s in seeds)} | mean |")
print("|---|---|" + "---|" * (len(seeds) + 1))
for (timeout, split), row in sorted(cells.items(), key=lambda kv: (kv[0][1].startswith("test"), kv[0][0])):
    mean = f"{sum(row.values()) / len(row):.1f}%" if len(row) == len(seeds) else "-"
    shown = " | ".join(f"{row[s]:g}%" if s in row else "-" for s in seeds)
    print(f"| {timeout}{' (dt, default)' if timeout == 20 else ''} | {split} | {shown} | {mean} |")
if "--json" in sys.argv:
    out = [{"timeout": t, "split": sp, "success": row} for (t, sp), row in sorted(cells.items())]
    Path(sys.argv[sys.argv.index("--json") + 1]).write_text(json.dumps(out, indent=1) + "\n")
