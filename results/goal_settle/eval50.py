"""Bring each seen pair of a lerobot-flap-reproduce run to 50 lerobot-eval episodes: the run's own 20
(seeds 900000000-900000019, batch 10) plus 30 more at --seed=900000020 (seeds 900000020-900000049, what
one 50-episode run would use), then print the table. Usage (from the repository root):
    .venv/bin/python results/goal_settle/eval50.py OUT TASK@CAMERA ...
"""

import json
import subprocess
import sys
from pathlib import Path

out, pairs = Path(sys.argv[1]), sys.argv[2:]
ckpt = out / "stages/train/flap/seed1000/run/checkpoints/last/pretrained_model"
bin_dir = Path(sys.executable).parent
rows = []
for pair in pairs:
    task, camera = pair.split("@")
    first = json.loads((out / f"stages/eval/flap/seed1000/{pair}/planner_false/eval_info.json").read_text())
    more_dir = out / f"eval50/{pair}"
    if not (more_dir / "eval_info.json").exists():
        cmd = [
            str(bin_dir / "lerobot-eval"),
            f"--policy.path={ckpt}",
            "--policy.use_planner=false",
            "--policy.device=cpu",
            "--env.type=flap_metaworld",
            f"--env.task={task}",
            f"--env.camera={camera}",
            "--env.image_size=48",
            "--env.episode_length=400",
            "--eval.n_episodes=30",
            "--eval.batch_size=10",
            "--seed=900000020",
            f"--output_dir={more_dir}",
        ]
        print("$", " ".join(cmd), flush=True)
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    more = json.loads((more_dir / "eval_info.json").read_text())
    wins = [s for r in (first, more) for s in r["per_task"][0]["metrics"]["successes"]]
    rows.append((pair, 100 * sum(wins) / len(wins), len(wins)))
    print(f"{pair}: {sum(wins)}/{len(wins)}", flush=True)
print("| pair | success | episodes |\n|---|---|---|")
for pair, rate, n in rows:
    print(f"| {pair} | {rate:.0f}% | {n} |")
print(f"| mean | {sum(r for _, r, _ in rows) / len(rows):.0f}% | {sum(n for *_, n in rows)} |")
