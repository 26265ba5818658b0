"""Gather a finished `lerobot-flap-reproduce` run into this folder (or DEST): its results.md/json, plan,
fine-tuning logs and figure, and stages.json (every stage's exact command and wall time, each evaluation's
success).

    python results/reproduce_cpu/gather.py RUN [DEST]   # RUN: the run's --output_dir; DEST: this folder
"""

import json
import shutil
import sys
from pathlib import Path

run = Path(sys.argv[1])
here = Path(sys.argv[2]) if len(sys.argv) > 2 else Path(__file__).parent
here.mkdir(parents=True, exist_ok=True)
for name in ("results.md", "results.json", "plan.json", "finetune_success.png"):
    if (run / name).exists():  # no figure from a run with --finetune=false
        shutil.copy(run / name, here / name)
for method in ("flap", "model_free"):
    logs = sorted(run.glob(f"stages/finetune/{method}/seed*/finetune_log.json"))
    for log in logs:  # finetune_<method>_log.json, or one per seed: finetune_<method>_seed<k>_log.json
        seed = f"_{log.parent.name}" if len(logs) > 1 else ""
        shutil.copy(log, here / f"finetune_{method}{seed}_log.json")
stages, success = {}, {}
for path in sorted((run / "stages").rglob("stage.json")):
    name = str(path.parent.relative_to(run / "stages"))
    stages[name] = json.loads(path.read_text())
    for info in path.parent.rglob("eval_info.json"):
        overall = json.loads(info.read_text())["overall"]
        success[name] = {k: overall[k] for k in ("pc_success", "avg_max_reward", "n_episodes")}
(here / "stages.json").write_text(json.dumps({"stages": stages, "success": success}, indent=1) + "\n")
