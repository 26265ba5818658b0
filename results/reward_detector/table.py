"""Per-episode maxima, AUCs and reward firing counts from probe.py's traces, and the figure.

python table.py NAME=traces.json [NAME=traces.json ...] --json summary.json --figure max_cos.png
"""

import argparse
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from sklearn.metrics import roc_auc_score  # noqa: E402

KEYS = ("cos", "cos_subgoal", "value", "neg_l2")
THRESHOLDS = (0.95, 0.98, 0.99)

parser = argparse.ArgumentParser()
parser.add_argument("runs", nargs="+")
parser.add_argument("--json")
parser.add_argument("--figure")
args = parser.parse_args()
summary = {}
fig, axes = plt.subplots(1, len(args.runs), figsize=(4.5 * len(args.runs), 3.2), sharey=True, squeeze=False)
for ax, run in zip(axes[0], args.runs, strict=True):
    name, path = run.split("=", 1)
    records = json.load(open(path))
    y = np.array([r["success"] for r in records])
    row = {"episodes": len(y), "solved": int(y.sum())}
    for key in KEYS:
        if key not in records[0]:
            continue
        best = np.array([max(r[key]) for r in records])
        row[f"auc_max_{key}"] = round(float(roc_auc_score(y, best)), 3)
    best = np.array([max(r["cos"]) for r in records])
    for t in THRESHOLDS:
        row[f"fires_at_{t}"] = {"solved": int((best[y] >= t).sum()), "failed": int((best[~y] >= t).sum())}
    summary[name] = row
    bins = np.linspace(0.85, 1.0, 31)
    ax.hist(best[~y], bins, alpha=0.6, label=f"failed ({(~y).sum()})")
    ax.hist(best[y], bins, alpha=0.6, label=f"solved ({y.sum()})")
    for t in (0.95, 0.99):
        ax.axvline(t, color="k", ls=":", lw=1)
    ax.set_title(f"{name}: AUC {row['auc_max_cos']:.2f}", fontsize=9)
    ax.set_xlabel("episode's max cos(mu_z, goal image's mu_z)")
    ax.legend(fontsize=8)
axes[0][0].set_ylabel("episodes")
fig.tight_layout()
print(json.dumps(summary, indent=1))
if args.json:
    json.dump(summary, open(args.json, "w"), indent=1)
if args.figure:
    fig.savefig(args.figure, dpi=120)
