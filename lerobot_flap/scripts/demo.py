"""``make demo``: the embedded default end to end on this machine, with nothing downloaded.

1. collects a small broad MetaWorld dataset with ``lerobot-flap-collect`` (configs/collect_demo.json: four
   tasks, two cameras, six demonstrations a pair, ``drawer-open-v3@corner3`` held out);
2. pre-trains FLAP on it with LeRobot's own ``lerobot-train`` (backbone stage, feature cache, latent stage;
   the actor also reads the robot state, as in configs/reproduce_cpu.json);
3. evaluates the checkpoint with ``lerobot-eval`` on two seen pairs (``reach-v3@corner``, whose target the
   policy must read from the goal image, and ``button-press-v3@corner``) and on the held-out pair, with
   the planner and without it (the paper's Model-Free baseline), on seeds the collection never used;
4. draws the planned subgoals and the representation t-SNE with ``lerobot-flap-plan`` (3 and 4 run side by
   side, one process per core, their output in ``outputs/demo/*.log``);
5. fine-tunes briefly online with ``lerobot-flap-finetune`` on the held-out pair and evaluates again;
6. prints a table of the success rates and the folder holding the figures.

Everything lands in ``outputs/demo``. A CPU-sized run: narrow backbone, few steps; the numbers it prints
are what this short pre-training gives, not the paper's.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

from ..utils import run_side_by_side

OUT = Path("outputs/demo")
REPO = "local/mw_demo"
TARGET = ("drawer-open-v3", "corner3")
SEEN = (("reach-v3", "corner"), ("button-press-v3", "corner"))
EVAL_EPISODES = 10
EVAL_SEED = 900_000_000  # lerobot-eval's seeds: none of them seeds a collected episode


def _command(name: str, *args: str) -> list[str]:
    return [str(Path(sys.executable).parent / name), *args]


def _run(name: str, *args: str) -> None:
    cmd = _command(name, *args)
    print("$", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True)


def _run_side_by_side(jobs: dict[str, list[str]]) -> None:
    """Run the commands ``jobs`` (name -> command) at once, one per CPU core, each on one thread with its
    output in ``OUT/<name>.log``. On this 2-core machine two one-thread ``lerobot-eval`` runs take as long as
    one (35-37 s for 10 episodes); one run on two threads with async envs, LeRobot's default, takes 65 s."""
    names, logs = list(jobs), [OUT / f"{name}.log" for name in jobs]
    for cmd in jobs.values():
        print("$", " ".join(cmd), flush=True)

    def done(i: int, returncode: int, start: float) -> None:
        if returncode != 0:
            raise RuntimeError(f"{names[i]} failed (exit {returncode}); its output is in {logs[i]}")
        print(f"  done: {names[i]} in {time.time() - start:.0f} s (log: {logs[i]})", flush=True)

    run_side_by_side(list(zip(jobs.values(), logs, strict=True)), on_exit=done)


def _eval(ckpt: Path, name: str, pair: tuple[str, str], use_planner: bool) -> tuple[str, list[str]]:
    """One evaluation cell: its output folder's name under ``OUT`` and its ``lerobot-eval`` command."""
    out = f"eval_{name}_{pair[0]}@{pair[1]}_planner_{str(use_planner).lower()}"
    return out, _command(
        "lerobot-eval",
        f"--policy.path={ckpt}",
        f"--policy.use_planner={str(use_planner).lower()}",
        "--policy.device=cpu",
        "--env.type=flap_metaworld",
        f"--env.task={pair[0]}",
        f"--env.camera={pair[1]}",
        "--env.episode_length=150",
        f"--eval.n_episodes={EVAL_EPISODES}",
        "--eval.batch_size=5",
        "--eval.use_async_envs=false",  # 5 worker processes would each import torch and LeRobot: +25 s here
        f"--output_dir={OUT / out}",
        f"--seed={EVAL_SEED}",
    )


def _success(out: str) -> float:
    return json.loads((OUT / out / "eval_info.json").read_text())["overall"]["pc_success"]


def main() -> None:
    if OUT.exists():
        shutil.rmtree(OUT)
    OUT.mkdir(parents=True)
    t0 = time.time()
    root = OUT / "data" / "mw_demo"
    print(f"[1/5] collecting broad data at {root} ({TARGET[0]}@{TARGET[1]} held out)")
    _run(
        "lerobot-flap-collect",
        "--config_path=configs/collect_demo.json",
        f"--root={root}",
        f"--repo_id={REPO}",
    )

    run = OUT / "train"
    print(f"[2/5] pre-training FLAP with lerobot-train -> {run}")
    _run(
        "lerobot-train",
        "--policy.type=flap",
        f"--dataset.repo_id={REPO}",
        f"--dataset.root={root}",
        f"--output_dir={run}",
        "--policy.push_to_hub=false",
        "--policy.device=cpu",
        "--steps=4500",
        "--batch_size=64",
        "--save_freq=4500",
        "--log_freq=250",
        "--num_workers=0",
        "--policy.backbone.steps=500",
        "--policy.backbone.hidden_channels=32",
        "--policy.backbone.residual_channels=32",
        "--policy.backbone.num_residual_layers=1",
        "--policy.affordance.dt=20",
        "--policy.iql.discount=0.98",
        "--policy.planner.v_min=-20",
        "--policy.planner.v_max=-5",
        "--policy.use_state=true",
    )
    ckpt = run / "checkpoints" / "last" / "pretrained_model"

    seen_names = " and ".join(f"{task}@{camera}" for task, camera in SEEN)
    figures = OUT / "figures"
    print(
        f"[3/5] evaluating on the seen pairs {seen_names} and on the held-out pair {TARGET[0]}@{TARGET[1]}; "
        f"[4/5] planning diagnostics -> {figures}"
    )
    seen_cells = {pair: _eval(ckpt, "pretrained", pair, False) for pair in SEEN}
    target_cells = {planner: _eval(ckpt, "pretrained", TARGET, planner) for planner in (True, False)}
    plan = _command(
        "lerobot-flap-plan",
        f"--policy.path={ckpt}",
        f"--dataset.repo_id={REPO}",
        f"--dataset.root={root}",
        "--episode=0",
        "--tsne_episodes=6",
        f"--output={figures / 'plan.png'}",
    )
    _run_side_by_side(dict([*seen_cells.values(), *target_cells.values(), ("plan", plan)]))
    seen = {pair: _success(out) for pair, (out, _) in seen_cells.items()}
    with_planner, model_free = (_success(target_cells[planner][0]) for planner in (True, False))

    tuned = OUT / "finetune"
    print(f"[5/5] online fine-tuning on {TARGET[0]}@{TARGET[1]} -> {tuned}")
    _run(
        "lerobot-flap-finetune",
        f"--policy.path={ckpt}",
        f"--dataset.repo_id={REPO}",
        f"--dataset.root={root}",
        "--env.type=flap_metaworld",
        f"--env.task={TARGET[0]}",
        f"--env.camera={TARGET[1]}",
        "--env.episode_length=100",
        "--online_episodes=20",
        "--n_envs=5",
        "--eval_every=20",  # before and after; the pre-trained checkpoint's held-out number is above
        f"--eval_episodes={EVAL_EPISODES}",
        "--batch_size=128",
        "--updates_per_step=0.5",
        f"--output_dir={tuned}",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
    )
    tuned_ckpt = tuned / "checkpoints" / "last" / "pretrained_model"
    tuned_cell = _eval(tuned_ckpt, "finetuned", TARGET, True)
    _run_side_by_side(dict([tuned_cell]))
    after = _success(tuned_cell[0])
    shutil.copy(tuned / "success_curve.png", figures / "finetune_success_curve.png")

    print()
    print(f"| lerobot-eval, {EVAL_EPISODES} episodes of 150 steps each | success |")
    print("|---|---|")
    for (task, camera), rate in seen.items():
        print(f"| seen {task}@{camera}, offline pre-training, planner off | {rate:.0f}% |")
    print(f"| held-out {TARGET[0]}@{TARGET[1]}, FLAP, planner on | {with_planner:.0f}% |")
    print(f"| held-out, Model-Free (planner off) | {model_free:.0f}% |")
    print(f"| held-out, FLAP after 20 online episodes, planner on | {after:.0f}% |")
    print()
    print(f"figures: {figures.resolve()}")
    print(f"demo finished in {time.time() - t0:.0f} s; everything is in {OUT.resolve()}")


if __name__ == "__main__":
    main()
