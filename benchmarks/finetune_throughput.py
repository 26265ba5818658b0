"""Fine-tuning throughput on this machine: env steps/s during collection, gradient steps/s, and the share
of wall time spent rendering/stepping the env, planning, acting (encoding + policy) and updating.

Builds its own tiny checkpoint first (a short collection and pre-training), so it needs nothing else.

    MUJOCO_GL=egl .venv/bin/python benchmarks/finetune_throughput.py [--episodes 10] [--n-envs 5]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import torch  # noqa: E402
from lerobot.configs.policies import PreTrainedConfig  # noqa: E402
from lerobot.datasets.lerobot_dataset import LeRobotDataset  # noqa: E402
from lerobot.policies.factory import make_policy, make_pre_post_processors  # noqa: E402
from lerobot.processor import NormalizerProcessorStep  # noqa: E402
from tiny_checkpoint import REPO_ID, tiny_checkpoint  # noqa: E402  (benchmarks/tiny_checkpoint.py)

import lerobot_flap  # noqa: E402,F401
from lerobot_flap.envs.configs import FLAPMetaWorldEnvConfig  # noqa: E402
from lerobot_flap.online.tuner import FineTuner, Mixing, OfflineTransitions  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--n-envs", type=int, default=5)
    parser.add_argument("--episode-length", type=int, default=100)
    parser.add_argument("--batch", type=int, default=256)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root, ckpt = tiny_checkpoint(Path(tmp))
        cfg = PreTrainedConfig.from_pretrained(ckpt)
        cfg.pretrained_path = ckpt
        dataset = LeRobotDataset(REPO_ID, root=root)
        policy = make_policy(cfg, ds_meta=dataset.meta)
        pre, post = make_pre_post_processors(cfg, pretrained_path=str(ckpt))
        normalizer = next(s for s in pre.steps if isinstance(s, NormalizerProcessorStep))
        mixing = Mixing(batch_size=args.batch, offline_fraction=0.6, next_fraction=0.1, future_fraction=0.6)
        tuner = FineTuner(
            policy,
            OfflineTransitions.from_dataset(dataset, normalizer),
            mixing=mixing,
            reward_threshold=0.99,  # lerobot-flap-finetune's defaults, here and in the envs below
            lr=3e-4,
            seed=0,
        )

        plan_s = 0.0
        plan = policy.plan

        def timed_plan(*a, **k):
            nonlocal plan_s
            t0 = time.perf_counter()
            out = plan(*a, **k)
            plan_s += time.perf_counter() - t0
            return out

        policy.plan = timed_plan
        env_cfg = FLAPMetaWorldEnvConfig(
            task="drawer-open-v3",
            camera="corner3",
            episode_length=args.episode_length,
            terminate_on_success=False,
        )
        vec = env_cfg.create_envs(n_envs=args.n_envs)["drawer-open-v3"][0]
        env_s = act_s = update_s = 0.0
        steps = grad = 0
        start = time.perf_counter()
        for k in range(0, args.episodes, args.n_envs):
            episodes, timing = tuner.run_episodes(
                vec, pre, post, list(range(k, k + args.n_envs)), explore=True, record=True
            )
            n = sum(e["steps"] for e in episodes)
            env_s += timing["env_s"]
            act_s += timing["policy_s"]
            steps += n
            t0 = time.perf_counter()
            for _ in range(n):
                tuner.gradient_step()
                grad += 1
            update_s += time.perf_counter() - t0
        wall = time.perf_counter() - start
        vec.close()
    print(
        f"device cpu, torch threads {torch.get_num_threads()}, {args.n_envs} envs (sync), batch "
        f"{args.batch}, {args.episodes} episodes of {args.episode_length} steps"
    )
    print(
        f"collection: {steps / (env_s + act_s):6.1f} env steps/s (env + rendering + acting, planning "
        "included)"
    )
    print(f"updates:    {grad / update_s:6.1f} gradient steps/s")
    print(
        f"wall {wall:.1f} s: env stepping + rendering {env_s / wall:5.1%}, planning {plan_s / wall:5.1%}, "
        f"acting without planning {(act_s - plan_s) / wall:5.1%}, updates {update_s / wall:5.1%}"
    )


if __name__ == "__main__":
    main()
