"""Collect `run.sh SEEN_WORK VARIANT`'s evaluations and training times into results.json and print the table.

python results/seen_gap/gather.py SEEN_WORK

A run is named by its directory (`cosine`, `cosine_seed1001`, ...; `base`: SEEN_WORK's own seen_recipe run,
where evaluated); runs in results.json whose directory is not in SEEN_WORK (an earlier session's) are kept.
"""

import json
import re
import sys
from pathlib import Path

TASKS = ["drawer-open-v3", "drawer-close-v3", "button-press-v3", "push-v3", "reach-v3"]
HERE = Path(__file__).parent


def main(work: Path) -> None:
    out = HERE / "results.json"
    rows = json.loads(out.read_text()) if out.exists() else []
    runs = {p.parent.name: p.parent for p in sorted(work.glob("*/run"))}
    if any(work.glob("eval_*")):
        runs = {"base": work, **runs}
    rows = [row for row in rows if row["variant"] not in runs]
    for variant, run_dir in runs.items():
        for step_dir in sorted(run_dir.glob("eval_*")):
            overall = {
                t: json.loads(p.read_text())["overall"]
                for t in TASKS
                if (p := step_dir / t / "eval_info.json").exists()
            }
            rates = {t: o["pc_success"] for t, o in overall.items()}
            log = (run_dir / "train.log").read_text()
            step = int(step_dir.name.removeprefix("eval_"))
            checkpoint = run_dir / f"run/checkpoints/{step:06d}/pretrained_model"
            config = json.loads((checkpoint / "config.json").read_text())
            train_s = re.search(r"train ([0-9.]+) s", log)
            sensitivity = re.findall(r"actor/goal_sensitivity:([0-9.]+)", log)
            rows.append(
                {
                    "variant": variant,
                    "seed": json.loads((checkpoint / "train_config.json").read_text())["seed"],
                    "latent_steps": step - config["backbone"]["steps"],
                    "backbone_steps": config["backbone"]["steps"] or "seen_recipe's 3000 (init_from)",
                    "success": rates,
                    "mean": sum(rates.values()) / len(TASKS) if len(rates) == len(TASKS) else None,
                    "episodes_per_pair": {t: o["n_episodes"] for t, o in overall.items()},
                    "train_wall_s": float(train_s.group(1)) if train_s else None,
                    "final_goal_sensitivity": float(sensitivity[-1]) if sensitivity else None,
                }
            )
    out.write_text(json.dumps(rows, indent=2) + "\n")
    print("| variant | latent steps | " + " | ".join(TASKS) + " | mean |")
    print("|---" * (len(TASKS) + 3) + "|")
    for row in rows:
        cells = " | ".join(f"{row['success'][t]:.0f}%" if t in row["success"] else "-" for t in TASKS)
        mean = "-" if row["mean"] is None else f"**{row['mean']:.1f}%**"
        print(f"| {row['variant']} | {row['latent_steps']} | {cells} | {mean} |")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
