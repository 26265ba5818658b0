"""Collect `run.sh WORK`'s evaluations, the collection summary and the stage timings into results.json, and
print the table.

    python results/seen_recipe/gather.py WORK
"""

import json
import re
import shutil
import sys
from pathlib import Path

TASKS = ["drawer-open-v3", "drawer-close-v3", "button-press-v3", "push-v3", "reach-v3"]
HERE = Path(__file__).parent


def main(work: Path) -> None:
    rows = []
    for step_dir in sorted(work.glob("eval_*")):
        step, length = re.fullmatch(r"eval_(\d+)(?:_(\d+)steps)?", step_dir.name).groups()
        done = [task for task in TASKS if (step_dir / task / "eval_info.json").exists()]
        overall = {t: json.loads((step_dir / t / "eval_info.json").read_text())["overall"] for t in done}
        rates = {t: o["pc_success"] for t, o in overall.items()}
        rows.append(
            {
                "checkpoint_step": int(step),
                "latent_steps": int(step) - 3000,
                "episode_length": int(length or 200),
                "success": rates,
                "mean_max_reward": {t: o["avg_max_reward"] for t, o in overall.items()},
                "mean": sum(rates.values()) / len(rates) if len(done) == len(TASKS) else None,
                "episodes_per_pair": {t: o["n_episodes"] for t, o in overall.items()},
                "eval_wall_s": {t: float((step_dir / f"{t}.time").read_text().split()[-2]) for t in done},
            }
        )
    log = (work / "train.log").read_text().replace("\r", "\n")
    timing = re.search(r"FLAP timing: backbone stage ([0-9.]+) s, feature cache ([0-9.]+) s", log)
    train_s = re.search(r"train ([0-9.]+) s", log)
    more = work / "train_more.log"
    more_s = re.search(r"train_more ([0-9.]+) s", more.read_text()) if more.exists() else None
    collect_s = re.search(r"collect ([0-9.]+) s", (work / "collect.log").read_text())
    summary = json.loads((work / "data/meta/flap_collection_summary.json").read_text())
    shutil.copy(work / "data/meta/flap_collection_summary.json", HERE / "collection_summary.json")
    result = {
        "evaluations": rows,
        "wall_s": {
            "collect": float(collect_s.group(1)) if collect_s else None,
            "train": float(train_s.group(1)) if train_s else None,
            "train_resumed_to_60k": float(more_s.group(1)) if more_s else None,
            "backbone_stage": float(timing.group(1)),
            "feature_cache": float(timing.group(2)),
        },
        "episodes": sum(task["episodes"] for task in summary.values()),
    }
    (HERE / "results.json").write_text(json.dumps(result, indent=2) + "\n")
    print("| latent steps | episode length | " + " | ".join(TASKS) + " | mean |")
    print("|---" * (len(TASKS) + 3) + "|")
    for row in rows:
        cells = " | ".join(f"{row['success'][t]:.0f}%" if t in row["success"] else "-" for t in TASKS)
        mean = "-" if row["mean"] is None else f"**{row['mean']:.1f}%**"
        print(f"| {row['latent_steps']} | {row['episode_length']} | {cells} | {mean} |")
    print(json.dumps(result["wall_s"]))


if __name__ == "__main__":
    main(Path(sys.argv[1]))
