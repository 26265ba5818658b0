"""Collect `run.sh WORK ...`'s runs into results.json and a table on stdout.

    python results/awr_beta/gather.py WORK

Per run: the five seen-pair success rates (lerobot-eval, 50 episodes each), their mean, and the AWR weights'
statistics at the last logged step of the latent stage (`actor/weight_ess`, `actor/weight_clipped`,
`actor/adv_weight`).
"""

import json
import re
import sys
from pathlib import Path

TASKS = ["drawer-open-v3", "drawer-close-v3", "button-press-v3", "push-v3", "reach-v3"]
LOGGED = ["actor/weight_ess", "actor/weight_clipped", "actor/adv_weight", "actor/adv_mean"]


def last_logged(log: Path) -> dict[str, float]:
    """The last value lerobot-train logged for each of LOGGED."""
    text = log.read_text().replace("\r", "\n")
    return {key: float(re.findall(re.escape(key) + r":(-?[0-9.e+-]+)", text)[-1]) for key in LOGGED}


def main(work: Path) -> None:
    runs = []
    for out in sorted(work.glob("beta*_seed*")):
        beta, seed = re.fullmatch(r"beta(.+)_seed(\d+)", out.name).groups()
        infos = [out / f"eval_{task}" / "eval_info.json" for task in TASKS]
        if not all(info.exists() for info in infos):
            continue
        rates = {
            task: json.loads(info.read_text())["overall"]["pc_success"]
            for task, info in zip(TASKS, infos, strict=True)
        }
        log = out / "train.log"  # the pre-training run itself logs to WORK/train_base.log
        log = log if log.exists() else work / "train_base.log"
        runs.append(
            {
                "awr_beta": float(beta),
                "seed": int(seed),
                "success": rates,
                "mean": sum(rates.values()) / len(rates),
                "episodes_per_pair": 50,
                "final_step_logs": last_logged(log),
            }
        )
    runs.sort(key=lambda run: (run["awr_beta"], run["seed"]))
    (Path(__file__).parent / "results.json").write_text(json.dumps(runs, indent=2) + "\n")
    print("| awr_beta | seed | " + " | ".join(TASKS) + " | mean | weight ESS | weights at the clip |")
    print("|---" * (len(TASKS) + 5) + "|")
    for run in runs:
        cells = " | ".join(f"{run['success'][task]:.0f}%" for task in TASKS)
        logs = run["final_step_logs"]
        print(
            f"| {run['awr_beta']:g} | {run['seed']} | {cells} | **{run['mean']:.1f}%** | "
            f"{logs['actor/weight_ess']:.2f} | {logs['actor/weight_clipped']:.2f} |"
        )


if __name__ == "__main__":
    main(Path(sys.argv[1]))
