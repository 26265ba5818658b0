"""finetune_task_c.png: Task C fine-tuning curves, FLAP (planner on) against Model-Free (planner off), mean
and shaded spread over the fine-tuning seeds, drawn with lerobot-flap-reproduce's own figure. Usage (from
the repository root, with the lerobot-flap-finetune output folders of README.md):
    .venv/bin/python results/tasks_abc/figure.py FLAP_SEED1000 FLAP_SEED2000 FLAP_SEED3000 -- MF_SEED1000 MF_SEED2000 MF_SEED3000
"""

import json
import sys
from pathlib import Path

from lerobot_flap.reproduce import plot_finetune_comparison

args = sys.argv[1:]
split = args.index("--")
curves = {
    method: [json.loads((Path(run) / "finetune_log.json").read_text()) for run in runs]
    for method, runs in (("flap", args[:split]), ("model_free", args[split + 1 :]))
}
out = Path(__file__).with_name("finetune_task_c.png")
plot_finetune_comparison({"flap-task-c@corner": curves}, out)
print(f"wrote {out}")
