"""Every lerobot-eval cell under OUT (OUT/<cell>/eval_info.json): its success rate and per-episode successes
(a string of 0s and 1s, episode by episode) -> OUT/cells.json, printed too. Called by results/*/run.sh.
Usage: .venv/bin/python results/cells_json.py OUT"""

import json
import pathlib
import sys

out = pathlib.Path(sys.argv[1])
cells = {}
for f in sorted(out.glob("*/eval_info.json")):
    info = json.loads(f.read_text())
    episodes = "".join("01"[s] for s in info["per_task"][0]["metrics"]["successes"])
    cells[f.parent.name] = {"pc_success": info["overall"]["pc_success"], "successes": episodes}
(out / "cells.json").write_text(json.dumps(cells, indent=1) + "\n")
print(json.dumps(cells, indent=1))
