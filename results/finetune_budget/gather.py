"""Copy the runs' small outputs here and print the table: python results/finetune_budget/gather.py OUT."""

import json
import shutil
import sys
from pathlib import Path

out, here = Path(sys.argv[1]), Path(__file__).parent
print(
    "| run | lerobot-eval after 100 online episodes | exploring episodes solved, per 25 "
    "| in-run (10 episodes) at 0, 25, 50, 75, 100 |"
)
print("|---|---|---|---|")
for run in sorted(p.name for p in out.iterdir() if (p / "eval" / "eval_info.json").exists()):
    d = out / run
    overall = json.loads((d / "eval" / "eval_info.json").read_text())["overall"]
    (here / f"{run}_eval.json").write_text(
        json.dumps({k: v for k, v in overall.items() if "video" not in k}, indent=1) + "\n"
    )
    shutil.copy(d / "finetune_log.json", here / f"{run}_finetune_log.json")
    shutil.copy(d / "online_episodes.jsonl", here / f"{run}_online_episodes.jsonl")
    log = json.loads((d / "finetune_log.json").read_text())
    episodes = [json.loads(line) for line in (d / "online_episodes.jsonl").read_text().splitlines()]
    solved = [sum(e["success"] for e in episodes[i : i + 25]) for i in range(0, len(episodes), 25)]
    print(
        f"| {run} | {overall['pc_success']:g}% | {', '.join(map(str, solved))} | "
        f"{', '.join(f'{r["success_rate"]:.0%}' for r in log)} |"
    )
