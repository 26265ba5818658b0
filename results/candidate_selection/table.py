"""The table of results/candidate_selection: per run (method, training seed), each candidate's reward count
over its first exploring episodes, the pick, and the picked run's test success after fine-tuning.

    python results/candidate_selection/table.py OUT [--json results/candidate_selection/cells.json]
"""

import argparse
import json
import statistics
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("out", type=Path, help="run.sh's OUT")
    parser.add_argument("--json", type=Path, help="write the cells here too")
    args = parser.parse_args()
    cells = []
    for run in sorted(p for p in args.out.iterdir() if (p / "selection.json").exists()):
        selection = json.loads((run / "selection.json").read_text())
        evaluated = run / "eval" / "eval_info.json"
        log = json.loads((run / "finetune_log.json").read_text())
        cells.append(
            {
                "run": run.name,
                "reward_fired": [c["reward_fired"] for c in selection["candidates"]],
                "winner": selection["winner"],
                "winner_episodes": selection["winner_episodes"],
                "test_success": round(json.loads(evaluated.read_text())["overall"]["pc_success"], 1)
                if evaluated.exists()
                else None,
                "finetune_log": [[r["online_episodes"], r["success_rate"]] for r in log],
            }
        )
    print(
        "| run | the reward fired in each candidate's first exploring episodes | fine-tuned | test success |"
    )
    print("|---|---|---|---|")
    for c in cells:
        fired = ", ".join(map(str, c["reward_fired"]))
        print(f"| {c['run']} | {fired} | candidate {c['winner']} | {c['test_success']}% |")
    for method in sorted({c["run"].rsplit("_s", 1)[0] for c in cells}):
        rates = [
            c["test_success"]
            for c in cells
            if c["run"].startswith(method + "_s") and c["test_success"] is not None
        ]
        if rates:
            print(f"{method}: mean {statistics.mean(rates):.1f}% over {len(rates)} seeds ({rates})")
    if args.json:
        args.json.write_text(json.dumps(cells, indent=1) + "\n")


if __name__ == "__main__":
    main()
