"""Could a reward on the VQ-VAE features see success where the latent cosine cannot, and how near do the
failed online episodes come? For each episode in a ``lerobot-flap-finetune`` run's replay buffer:

* its goal image, re-rendered by the env's reset with the episode's seed (``--seed + k`` for the k-th online
  episode; checked against the goal latent the buffer recorded);
* how close its frames get to that goal: in the VQ-VAE feature space (L2, the released code's offline reward;
  the share of grid cells whose code is the goal's, of all cells and of those where the goal's code differs
  from the episode's first frame's) and in mu_z (cosine, the fine-tuning reward);
* the task's true distance to success, from replaying the episode's recorded actions from the same seed
  (MetaWorld's ``obj_to_target``; success is <= 0.03 m), checked against the recorded episode length.

Prints each measure's AUC for solved vs failed (0.5: no better than chance) and how near the failures came.

    python results/finetune_reward/goal_features.py DATA FT_RUN CKPT [--task T --camera C] [--json OUT]
"""

import argparse
import json

import numpy as np
import torch
from lerobot.configs.policies import PreTrainedConfig
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.envs.utils import preprocess_observation
from lerobot.policies.factory import make_policy, make_pre_post_processors
from sklearn.metrics import roc_auc_score
from tqdm import tqdm

import lerobot_policy_flap  # noqa: F401  (registers the policy type)
from lerobot_flap.envs.configs import FLAPMetaWorldEnvConfig
from lerobot_flap.online.buffer import TrajectoryBuffer
from lerobot_flap.online.loop import STATE_FILE


def median(x: list[float]) -> float:
    return float(np.median(x))


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("data")
    parser.add_argument("ft_run")
    parser.add_argument("ckpt")
    parser.add_argument("--task", default="drawer-open-v3")
    parser.add_argument("--camera", default="corner3")
    parser.add_argument("--image_size", type=int, default=48)
    parser.add_argument("--episode_length", type=int, default=400)
    parser.add_argument("--seed", type=int, default=1000, help="the fine-tuning run's --seed")
    parser.add_argument("--json")
    args = parser.parse_args()
    cfg = PreTrainedConfig.from_pretrained(args.ckpt)
    cfg.pretrained_path, cfg.device = args.ckpt, "cpu"
    policy = make_policy(cfg, ds_meta=LeRobotDataset("local/data", root=args.data).meta)
    pre, post = make_pre_post_processors(cfg, pretrained_path=args.ckpt)
    state = torch.load(f"{args.ft_run}/checkpoints/last/training_state/{STATE_FILE}", weights_only=False)
    buffer = TrajectoryBuffer(cfg.grid_size, cfg.action_dim, cfg.encoder.latent_dim, state_dim=cfg.state_dim)
    buffer.load_state_dict(state["tuner"]["buffer"])
    env = FLAPMetaWorldEnvConfig(
        task=args.task, camera=args.camera, image_size=args.image_size, episode_length=args.episode_length
    ).make_env()
    backbone, encoder = policy.backbone, policy.encoder
    rows, start = [], 0
    with torch.no_grad():
        for k, end in enumerate(tqdm(sorted(set(buffer.episode_end.tolist())), desc="episodes")):
            obs, _ = env.reset(seed=args.seed + k)
            _, goal_image = policy._observation_and_goal(
                pre(
                    preprocess_observation(
                        {
                            "pixels": {key: im[None] for key, im in obs["pixels"].items()},
                            "agent_pos": obs["agent_pos"][None],
                        }
                    )
                )
            )
            goal_codes = backbone.encode_codes(goal_image)  # (1, h, w)
            codes = buffer.codes[start:end]  # (T + 1, h, w): every frame, the last one's too
            f, fg = backbone.features_from_codes(codes), backbone.features_from_codes(goal_codes)
            mu, mu_g = encoder(f)[0], encoder(fg)[0]
            l2 = (f - fg).norm(dim=-1)
            match = (codes == goal_codes).float().flatten(1).mean(1)
            changed = codes[0] != goal_codes[0]  # (h, w): the cells the task should change
            changed_match = ((codes == goal_codes) & changed).flatten(1).sum(1) / changed.sum()
            cos = torch.nn.functional.cosine_similarity(mu, mu_g, dim=-1)
            actions = post(buffer.actions[start : end - 1]).numpy()  # what the env was given
            handle = []  # obj_to_target after each action
            for a in actions:
                *_, info = env._env.step(np.clip(a, -1.0, 1.0))
                handle.append(info["obj_to_target"])
                if info["success"]:
                    break
            handle = np.array([np.nan, *handle])  # frame t's distance: after t actions (frame 0: unknown)
            steps = end - start - 1
            best = int(l2[1:].argmin()) + 1
            rows.append(
                {
                    "seed": args.seed + k,
                    "steps": steps,
                    "solved": steps < args.episode_length,
                    "replay_steps": len(handle) - 1,
                    "goal_is_recorded": bool(torch.allclose(buffer.goals[end - 2], mu_g[0], atol=1e-4)),
                    "min_feature_l2": round(l2.min().item(), 3),
                    "max_code_match": round(match.max().item(), 4),
                    "changed_cells": int(changed.sum()),
                    "max_changed_match": round(changed_match.max().item(), 4),
                    "max_cos": round(cos.max().item(), 4),
                    "min_obj_to_target": round(float(np.nanmin(handle)), 4),
                    "obj_to_target_at_min_feature_l2": round(float(handle[best]), 4),
                }
            )
            start = end
    solved = [r for r in rows if r["solved"]]
    failed = [r for r in rows if not r["solved"]]
    print(
        f"{len(solved)} solved, {len(failed)} failed; re-rendered goal = recorded in "
        f"{sum(r['goal_is_recorded'] for r in rows)}/{len(rows)}; replay ends where the run did in "
        f"{sum(r['replay_steps'] == r['steps'] for r in rows)}/{len(rows)}"
    )
    print(
        "cells whose code differs between the first frame and the goal: median "
        f"{median([r['changed_cells'] for r in rows]):.0f}"
    )
    for key, sign in (
        ("min_feature_l2", -1),
        ("max_code_match", 1),
        ("max_changed_match", 1),
        ("max_cos", 1),
    ):
        s, fl = [r[key] for r in solved], [r[key] for r in failed]
        score = roc_auc_score([1] * len(s) + [0] * len(fl), [sign * x for x in s + fl])
        print(f"{key}: solved median {median(s):.3f}, failed median {median(fl):.3f}; AUC {score:.3f}")
    near = [r["min_obj_to_target"] for r in failed]
    print(
        f"failed episodes' closest approach to success (obj_to_target, success <= 0.03 m): median "
        f"{median(near):.3f} m; within 0.05 m: {sum(x <= 0.05 for x in near)}/{len(near)}, within 0.10 m: "
        f"{sum(x <= 0.10 for x in near)}/{len(near)}; at the frame nearest the goal in features: median "
        f"{median([r['obj_to_target_at_min_feature_l2'] for r in failed]):.3f} m (the drawer opens 0.2 m)"
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
