"""FLAP's plans and its lossy representation on dataset episodes, as figures (``lerobot-flap-plan``).

Writes two figures:

* ``--output`` (e.g. plan.png): for one episode, the subgoals planned from its first frame toward its last,
  in a 2-D t-SNE of the episode's encoded frames, with the dataset frame nearest to each subgoal (the
  paper's "planned subgoals" figure);
* ``<output stem>_tsne.png``: the lossy z space next to the VQ-VAE feature space for several episodes
  (the paper's t-SNE figure): each trajectory is a coloured line numbered at its start.

It also prints, per subgoal, the index of the nearest frame of the episode and the distance to it: a good
plan visits frames in increasing order.
"""

from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from sklearn.manifold import TSNE  # noqa: E402

from ..args import DatasetArg, PolicyPath  # noqa: E402
from ..errors import check  # noqa: E402
from .episodes import encode_episode, open_inputs, plan_episode  # noqa: E402


@dataclass
class PlanConfig:
    """What ``lerobot-flap-plan`` draws: one episode's planned subgoals, and episodes in the latent space."""

    policy: PolicyPath = field(default_factory=PolicyPath)
    dataset: DatasetArg = field(default_factory=DatasetArg)  # the dataset to draw episodes from
    episode: int = 0  # the episode whose first and last frames are the start and the goal
    tsne_episodes: int = 9  # how many episodes (from episode on) the second figure compares
    subsample: int = 5  # plot every n-th frame in the second figure (the paper: 5)
    output: Path = Path("plan.png")  # path of the planned-subgoals figure
    seed: int = 0  # the t-SNE embedding's random seed


def _tsne(x: np.ndarray, seed: int) -> np.ndarray:
    return TSNE(
        n_components=2, perplexity=float(min(30, max(2, len(x) - 1))), init="pca", random_state=seed
    ).fit_transform(x)


def planned_subgoals_figure(images, z, subgoals, nearest, path: Path, seed: int = 0) -> None:
    points = _tsne(torch.cat([z, subgoals]).numpy(), seed)
    traj, sub = points[: len(z)], points[len(z) :]
    k = len(subgoals)
    fig = plt.figure(figsize=(3 + 1.6 * k, 5))
    ax = fig.add_axes([0.05, 0.3, 0.9, 0.65])
    ax.plot(traj[:, 0], traj[:, 1], "-", color="tab:blue", alpha=0.6, label="episode")
    ax.scatter(traj[[0, -1], 0], traj[[0, -1], 1], c="tab:orange", s=80, zorder=3, label="start / goal")
    ax.scatter(sub[:, 0], sub[:, 1], c="navy", s=50, zorder=4, label="planned subgoals")
    for i, (x, y) in enumerate(sub):
        ax.annotate(str(i + 1), (x, y), textcoords="offset points", xytext=(4, 4))
    ax.set_xticks([]), ax.set_yticks([])
    ax.legend(loc="best", fontsize=8)
    ax.set_title("Planned subgoals in the lossy latent space (t-SNE)")
    for i, t in enumerate(nearest):
        inset = fig.add_axes([0.05 + i * 0.9 / k, 0.02, 0.9 / k - 0.01, 0.24])
        inset.imshow(images[t].permute(1, 2, 0).numpy())
        inset.set_title(f"subgoal {i + 1}: frame {t}", fontsize=8)
        inset.axis("off")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def representation_figure(
    episodes: list[tuple[int, torch.Tensor, torch.Tensor]], subsample: int, path: Path, seed: int = 0
) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(11, 5))
    colors = plt.cm.tab10(np.linspace(0, 1, max(10, len(episodes))))
    for ax, which, title in [(axes[0], 1, "FLAP lossy representation z"), (axes[1], 2, "VQ-VAE features")]:
        data = [e[which][::subsample] for e in episodes]
        points = _tsne(torch.cat(data).numpy(), seed)
        offset = 0
        for i, (ep, d) in enumerate(zip([e[0] for e in episodes], data, strict=True)):
            p = points[offset : offset + len(d)]
            offset += len(d)
            ax.plot(p[:, 0], p[:, 1], "-o", ms=2, color=colors[i], alpha=0.8)
            ax.annotate(str(ep), p[0], fontsize=9, weight="bold", color=colors[i])
        ax.set_title(title), ax.set_xticks([]), ax.set_yticks([])
    fig.suptitle(
        f"t-SNE of {len(episodes)} trajectories (every {subsample} frames; numbers: episode at its start)"
    )
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plan_figures(cfg: PlanConfig) -> tuple[Path, Path]:
    check(cfg.tsne_episodes >= 1, "tsne_episodes", cfg.tsne_episodes, "must be >= 1")
    check(cfg.subsample >= 1, "subsample", cfg.subsample, "must be >= 1")
    policy, dataset = open_inputs(
        cfg.policy.path, cfg.policy.device, cfg.dataset, cfg.episode, "episode", "lerobot-flap-plan"
    )
    images, z, _ = encode_episode(policy, dataset, cfg.episode)
    subgoals, nearest, dist = plan_episode(policy, z)
    out = Path(cfg.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    planned_subgoals_figure(images, z, subgoals, nearest, out, cfg.seed)
    print(f"episode {cfg.episode} ({len(z)} frames): subgoal -> nearest frame (latent distance)")
    for i, (t, d) in enumerate(zip(nearest, dist, strict=True)):
        print(f"  subgoal {i + 1}: frame {t:4d}  ({d:.3f})")
    print(f"  frames in increasing order: {all(a <= b for a, b in zip(nearest, nearest[1:], strict=False))}")
    last = min(dataset.meta.total_episodes, cfg.episode + cfg.tsne_episodes)
    episodes = [(e, *encode_episode(policy, dataset, e)[1:]) for e in range(cfg.episode, last)]
    tsne_path = out.with_name(out.stem + "_tsne" + out.suffix)
    representation_figure(episodes, cfg.subsample, tsne_path, cfg.seed)
    print(f"wrote {out} and {tsne_path}")
    return out, tsne_path
