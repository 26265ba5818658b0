"""Collect a `results/heldout_four_cameras` work dir's evaluations, fine-tuning curves and wall times into
OUT/results.json (OUT: beside this file unless given) and print the table.

python results/heldout_cosine/gather.py WORK [OUT]

Cells are every `eval_info.json` under WORK/eval (`run.sh`'s pairs, `latent.sh NAME`'s, `ft.sh NAME`'s
`finetuned_NAME`), named by their path; times are WORK/*_time.txt; curves are WORK/ft/NAME/finetune_log.json.
"""

import json
import sys
from pathlib import Path

HERE = Path(__file__).parent


def main(work: Path, out: Path = HERE) -> None:
    cells = {}
    for info in sorted((work / "eval").glob("**/eval_info.json")):
        overall = json.loads(info.read_text())["overall"]
        cells[str(info.parent.relative_to(work / "eval"))] = {
            k: overall[k] for k in ("pc_success", "avg_max_reward", "n_episodes")
        }
    wall_s = {
        p.name.removesuffix("_time.txt"): float(p.read_text().split()[0])
        for p in sorted(work.glob("*_time.txt"))
        if p.read_text().strip()  # a stage killed before it finished leaves its time file empty
    }
    curves = {}
    for log in sorted(work.glob("ft/*/finetune_log.json")):
        rows = json.loads(log.read_text())
        curves[log.parent.name] = [
            (r["online_episodes"], r["success_rate"]) for r in rows if "success_rate" in r
        ]
    (out / "results.json").write_text(
        json.dumps({"success": cells, "finetune_curves": curves, "wall_s": wall_s}, indent=1) + "\n"
    )
    print("| cell | success | mean max reward | episodes |")
    print("|---|---|---|---|")
    for name, c in cells.items():
        print(f"| `{name}` | {c['pc_success']:.0f}% | {c['avg_max_reward']:.2f} | {c['n_episodes']} |")
    for name, curve in curves.items():
        print(f"{name}: " + ", ".join(f"{rate * 100:.0f}% at {n}" for n, rate in curve))


if __name__ == "__main__":
    main(*map(Path, sys.argv[1:3]))
