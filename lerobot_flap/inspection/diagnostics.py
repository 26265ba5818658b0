"""Offline checks of a FLAP checkpoint on held-out episodes (``lerobot-flap-diagnose``), where no simulator
can score success (real-robot data such as Bridge). What to look at before putting a checkpoint on a robot:

* along each episode, the lossy latent distance ||mu_t - mu_T|| to the episode's final frame should shrink
  and the value V(z_t, z_T) should rise toward 0;
* subgoals planned from the first frame toward the last should land near frames the episode actually
  visits, in increasing order.

Prints a table per episode (rank correlations of distance and value with time, the planned subgoals'
nearest frames and distances) and writes a figure of the curves.

    lerobot-flap-diagnose --policy.path=CKPT --dataset.repo_id=local/bridge --dataset.root=DIR \
        --episodes='[0,1,2]' --output=diagnostics.png
"""

from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from ..args import DatasetArg, PolicyPath  # noqa: E402
from .episodes import encode_episode, open_inputs, plan_episode  # noqa: E402


@dataclass
class DiagnoseConfig:
    """What ``lerobot-flap-diagnose`` checks: a checkpoint's distances, values and plans along episodes."""

    policy: PolicyPath = field(default_factory=PolicyPath)
    dataset: DatasetArg = field(default_factory=DatasetArg)
    episodes: list[int] = field(default_factory=list)  # the held-out episodes to check (default: the last 5)
    output: Path = Path("diagnostics.png")  # the figure's path


def _rank_correlation(x: np.ndarray, y: np.ndarray) -> float:
    """Spearman's rho (ties broken by order), in [-1, 1]."""
    rx, ry = np.argsort(np.argsort(x)), np.argsort(np.argsort(y))
    if rx.std() == 0 or ry.std() == 0:
        return 0.0
    return float(np.corrcoef(rx, ry)[0, 1])


@torch.no_grad()
def diagnose_episode(policy, dataset, episode: int) -> dict:
    _, z, _ = encode_episode(policy, dataset, episode)
    goal = z[-1:].expand_as(z)
    device = policy.num_updates.device
    distance = (z - goal).norm(dim=-1).numpy()
    value = policy.value(z.to(device), goal.to(device)).cpu().numpy()
    t = np.arange(len(z))
    _, nearest, dist = plan_episode(policy, z)
    return {
        "episode": episode,
        "distance": distance,
        "value": value,
        "rho_distance": _rank_correlation(t[:-1], distance[:-1]),
        "rho_value": _rank_correlation(t, value),
        "nearest": nearest,
        "subgoal_distance": dist,
        "ordered": all(a <= b for a, b in zip(nearest, nearest[1:], strict=False)),
    }


def diagnose(cfg: DiagnoseConfig) -> list[dict]:
    policy, dataset = open_inputs(
        cfg.policy.path, cfg.policy.device, cfg.dataset, cfg.episodes, "episodes", "lerobot-flap-diagnose"
    )
    n = dataset.meta.total_episodes
    episodes = cfg.episodes or list(range(max(0, n - 5), n))
    results = [diagnose_episode(policy, dataset, e) for e in episodes]
    print(
        "episode | frames | rho(t, distance to goal) | rho(t, V) | planned subgoals -> nearest frames "
        "(distance)"
    )
    for r in results:
        subs = ", ".join(f"{t} ({d:.2f})" for t, d in zip(r["nearest"], r["subgoal_distance"], strict=True))
        print(
            f"{r['episode']:7d} | {len(r['distance']):6d} | {r['rho_distance']:+24.2f} | "
            f"{r['rho_value']:+9.2f} | "
            f"{subs}{'' if r['ordered'] else '  (out of order)'}"
        )
    good_d = sum(r["rho_distance"] < 0 for r in results)
    good_v = sum(r["rho_value"] > 0 for r in results)
    print(
        f"distance shrinks toward the goal in {good_d}/{len(results)} episodes; V rises in "
        f"{good_v}/{len(results)}; "
        f"plans in visiting order in {sum(r['ordered'] for r in results)}/{len(results)}"
    )

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for r in results:
        t = np.arange(len(r["distance"])) / max(1, len(r["distance"]) - 1)
        axes[0].plot(t, r["distance"], label=f"episode {r['episode']}")
        axes[1].plot(t, r["value"])
        axes[0].scatter(
            np.array(r["nearest"]) / max(1, len(r["distance"]) - 1),
            r["distance"][r["nearest"]],
            marker="x",
            color="k",
            zorder=3,
        )
    axes[0].set(
        title="latent distance to the final frame (x: planned subgoals' nearest frames)",
        xlabel="episode progress",
        ylabel="||mu_t - mu_T||",
    )
    axes[1].set(title="value V(z_t, z_T)", xlabel="episode progress", ylabel="V")
    axes[0].legend(fontsize=7)
    out = Path(cfg.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    print(f"wrote {out}")
    return results
