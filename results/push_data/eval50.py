"""50 lerobot-eval episodes (seeds 900000000-900000049, never collected) per seen pair of one checkpoint,
planner off (``--planner``: on, in OUTDIR/TASK@CAMERA+planner); ``--set=--policy.X=V`` (repeatable) passes
a policy override to lerobot-eval and tags the folder (``+X=V``). A finished pair is reused. Prints the table
and writes OUTDIR/summary.json (summary_planner.json, with the tags). Usage:
    .venv/bin/python results/push_data/eval50.py CKPT OUTDIR TASK@CAMERA ... [--planner] [--set=--policy.X=V]
"""

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

parser = argparse.ArgumentParser()
parser.add_argument("ckpt")
parser.add_argument("out", type=Path)
parser.add_argument("pairs", nargs="+")
parser.add_argument("--planner", action="store_true")
parser.add_argument("--set", action="append", default=[], help="a lerobot-eval --policy.X=V override")
args = parser.parse_args()
ckpt, out, pairs = args.ckpt, args.out, args.pairs
tag = ("+planner" if args.planner else "") + "".join("+" + f.removeprefix("--policy.") for f in args.set)
bin_dir = Path(sys.executable).parent
rows = {}
for pair in pairs:
    task, camera = pair.split("@")
    pair_dir = out / (pair + tag)
    if not (pair_dir / "eval_info.json").exists():
        cmd = [
            str(bin_dir / "lerobot-eval"),
            f"--policy.path={ckpt}",
            f"--policy.use_planner={str(args.planner).lower()}",
            "--policy.device=cpu",
            "--env.type=flap_metaworld",
            f"--env.task={task}",
            f"--env.camera={camera}",
            "--env.image_size=48",
            "--env.episode_length=400",
            "--eval.n_episodes=50",
            "--eval.batch_size=10",
            "--seed=900000000",
            f"--output_dir={pair_dir}",
            *args.set,
        ]
        print("$", " ".join(cmd), flush=True)
        start = time.time()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        (pair_dir / "wall_s.txt").write_text(f"{time.time() - start:.0f}\n")
    wins = json.loads((pair_dir / "eval_info.json").read_text())["per_task"][0]["metrics"]["successes"]
    rows[pair] = {"success": 100 * sum(wins) / len(wins), "episodes": len(wins)}
    print(f"{pair}: {sum(wins)}/{len(wins)}", flush=True)
mean = sum(r["success"] for r in rows.values()) / len(rows)
summary = {"checkpoint": ckpt, "planner": args.planner, "overrides": args.set, "pairs": rows, "mean": mean}
summary_name = f"summary{tag.replace('+', '_')}.json"
(out / summary_name).write_text(json.dumps(summary, indent=1) + "\n")
print("| pair | success | episodes |\n|---|---|---|")
for pair, r in rows.items():
    print(f"| {pair} | {r['success']:.0f}% | {r['episodes']} |")
print(f"| mean | {mean:.1f}% | {sum(r['episodes'] for r in rows.values())} |")
