"""The VIB's state along a latent stage, from lerobot-train's logs: one row per logged step.

    python results/heldout_vib/table.py results/heldout_vib/*_train_log.txt

`encoder/kl` is the VIB's KL (nats, summed over the 128 latent dimensions), `encoder/active_dims` how many
dimensions carry more than the collapse threshold; `value/v_min`, `value/v_max` the value's range over the
batch (flat when the latent says nothing), `actor/goal_sensitivity` the action change when the goal is
swapped for another sample's.
"""

import re
import sys
from pathlib import Path

KEYS = ["encoder/kl", "encoder/active_dims", "value/v_min", "value/v_max", "actor/goal_sensitivity"]


def rows(log: Path) -> list[tuple[str, list[float]]]:
    out = []
    for line in log.read_text().splitlines():
        step = re.search(r" step:(\S+) ", line)
        values = [re.search(re.escape(k) + r":(-?[0-9.e+-]+)", line) for k in KEYS]
        if step and all(values):  # the latent stage's lines (the backbone stage logs none of KEYS)
            out.append((step.group(1), [float(v.group(1)) for v in values]))
    return out


def main(logs: list[str]) -> None:
    for log in map(Path, logs):
        print(f"== {log.name}")
        print("step  " + "  ".join(KEYS))
        for step, values in rows(log)[::4] + rows(log)[-1:]:
            print(f"{step:5s} " + "  ".join(f"{v:9.3f}" for v in values))


if __name__ == "__main__":
    main(sys.argv[1:])
