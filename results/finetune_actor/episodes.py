"""Does the fine-tuning reward tell a solved online episode from a failed one? For each episode in a
``lerobot-flap-finetune`` run's replay buffer: its length (the env ends a solved episode early), and how close
mu_z gets to the final goal (the last commanded target of the episode, which the planner sets to the goal
image's mu_z): the max cosine (the reward fires at >= ``--reward_threshold``), the min L2, the value V.

    python results/finetune_actor/episodes.py DATA FT_RUN CKPT [--json OUT] [--figure PNG]

DATA: the offline dataset root (its metadata builds the policy); FT_RUN: the fine-tuning ``--output_dir``;
CKPT: the pre-trained ``pretrained_model`` whose encoder and value are read.
"""

import argparse
import json
from pathlib import Path

import torch
from lerobot.configs.policies import PreTrainedConfig
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.policies.factory import make_policy

import lerobot_policy_flap  # noqa: F401  (registers the policy type)
from lerobot_flap.online.buffer import TrajectoryBuffer
from lerobot_flap.online.loop import STATE_FILE


def auc(positive: list[float], negative: list[float]) -> float:
    """P(a positive's score > a negative's), ties counting half."""
    wins = sum((p > n) + 0.5 * (p == n) for p in positive for n in negative)
    return wins / (len(positive) * len(negative))


def main() -> None:
    formatter = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=formatter)
    parser.add_argument("data")
    parser.add_argument("ft_run")
    parser.add_argument("ckpt")
    parser.add_argument("--json")
    parser.add_argument("--figure", help="a PNG: the histograms of the max cosine, solved and failed")
    parser.add_argument("--episode_length", type=int, default=400)
    args = parser.parse_args()
    cfg = PreTrainedConfig.from_pretrained(args.ckpt)
    cfg.pretrained_path, cfg.device = args.ckpt, "cpu"
    policy = make_policy(cfg, ds_meta=LeRobotDataset("local/data", root=args.data).meta)
    state = torch.load(f"{args.ft_run}/checkpoints/last/training_state/{STATE_FILE}", weights_only=False)
    buffer = TrajectoryBuffer(cfg.grid_size, cfg.action_dim, cfg.encoder.latent_dim, state_dim=cfg.state_dim)
    buffer.load_state_dict(state["tuner"]["buffer"])
    rows, start = [], 0
    with torch.no_grad():
        for end in sorted(set(buffer.episode_end.tolist())):
            mu = policy.encoder(policy.backbone.features_from_codes(buffer.codes[start:end]))[0]
            goal = buffer.goals[end - 2]  # the target of the episode's last action: the final goal
            cos = torch.nn.functional.cosine_similarity(mu, goal[None], dim=-1)
            value = policy.value(mu, goal[None].expand_as(mu))
            rows.append(
                {
                    "steps": end - start - 1,
                    "solved": end - start - 1 < args.episode_length,
                    "max_cos": round(cos.max().item(), 4),
                    "last_cos": round(cos[-1].item(), 4),
                    "min_l2": round((mu - goal).norm(dim=-1).min().item(), 3),
                    "max_v": round(value.max().item(), 2),
                }
            )
            start = end
    solved = [r for r in rows if r["solved"]]
    failed = [r for r in rows if not r["solved"]]
    for name, group in (("solved", solved), ("failed", failed)):
        if not group:
            continue
        print(
            f"{name}: {len(group)} episodes; max cos to the goal "
            f"{min(r['max_cos'] for r in group):.3f}..{max(r['max_cos'] for r in group):.3f} "
            f"(>= 0.95 in {sum(r['max_cos'] >= 0.95 for r in group)}); min L2 "
            f"{min(r['min_l2'] for r in group):.2f}..{max(r['min_l2'] for r in group):.2f}; max V "
            f"{min(r['max_v'] for r in group):.1f}..{max(r['max_v'] for r in group):.1f}"
        )
    if solved and failed:  # 0.5: the measure cannot tell a solved episode from a failed one
        for key, sign in (("max_cos", 1), ("min_l2", -1), ("max_v", 1)):
            score = auc([sign * r[key] for r in solved], [sign * r[key] for r in failed])
            print(f"AUC of {key} for solved vs failed: {score:.3f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    if args.figure:
        plot(solved, failed, args.figure, f"online episodes of {Path(args.ft_run).name}")


def plot(solved: list[dict], failed: list[dict], path: str, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    bins = [0.80 + 0.005 * i for i in range(41)]
    for name, group in (("failed", failed), ("solved", solved)):
        ax.hist([r["max_cos"] for r in group], bins=bins, alpha=0.6, label=f"{name} ({len(group)})")
    ax.axvline(0.95, color="k", ls="--", lw=1, label="reward threshold 0.95")
    ax.set(xlabel="max over the episode of cos(mu_z, goal)", ylabel="online episodes", title=title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
