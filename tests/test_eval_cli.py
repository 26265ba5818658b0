"""lerobot-eval end to end on flap_metaworld with a FLAP checkpoint: planner on (default) on the tabletop's
Task C, off on a MetaWorld task."""

import json

import pytest

from tests.helpers import run_cli


@pytest.mark.parametrize("planner, task", [("true", "flap-task-c"), ("false", "drawer-open-v3")])
def test_lerobot_eval_runs_flap_on_flap_metaworld(metaworld_checkpoint, tmp_path, planner, task):
    out = tmp_path / f"eval_{planner}"
    result = run_cli(
        [
            "lerobot-eval",
            f"--policy.path={metaworld_checkpoint['ckpt']}",
            f"--policy.use_planner={planner}",
            "--policy.device=cpu",
            "--policy.planner.num_samples=128",
            "--env.type=flap_metaworld",
            f"--env.task={task}",
            "--env.camera=corner3",
            "--env.episode_length=12",
            "--eval.n_episodes=2",
            "--eval.batch_size=2",
            f"--output_dir={out}",
        ]
    )
    assert result.returncode == 0, result.stderr[-3000:]
    info = json.loads((out / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 2
    assert 0.0 <= info["overall"]["pc_success"] <= 100.0


def test_lerobot_flap_plan_writes_both_figures(metaworld_checkpoint, tmp_path):
    out = tmp_path / "figs" / "plan.png"
    result = run_cli(
        [
            "lerobot-flap-plan",
            f"--policy.path={metaworld_checkpoint['ckpt']}",
            f"--dataset.repo_id={metaworld_checkpoint['repo_id']}",
            f"--dataset.root={metaworld_checkpoint['root']}",
            "--episode=1",
            "--tsne_episodes=3",
            f"--output={out}",
        ]
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert out.stat().st_size > 10_000 and (tmp_path / "figs" / "plan_tsne.png").stat().st_size > 10_000
    assert result.stdout.count("nearest frame") == 1 and "subgoal 4: frame" in result.stdout


@pytest.mark.parametrize(
    "command, flags, message",
    [
        ("lerobot-flap-plan", ["--episode=99"], "error: --episode=99: episode(s) [99] out of range"),
        (
            "lerobot-flap-diagnose",
            ["--episodes=[0,99]"],
            "error: --episodes=[0,99]: episode(s) [99] out of range",
        ),
        (
            "lerobot-flap-plan",
            ["--policy.path=/no/such/ckpt"],
            "error: --policy.path=/no/such/ckpt: no such folder",
        ),
        (
            "lerobot-flap-diagnose",
            ["--dataset.root=/tmp"],
            "error: --dataset.root=/tmp: holds no LeRobotDataset",
        ),
    ],
)
def test_plan_and_diagnose_refuse_bad_input_in_one_line(
    metaworld_checkpoint, tmp_path, command, flags, message
):
    result = run_cli(
        [
            command,
            f"--policy.path={metaworld_checkpoint['ckpt']}",
            f"--dataset.repo_id={metaworld_checkpoint['repo_id']}",
            f"--dataset.root={metaworld_checkpoint['root']}",
            f"--output={tmp_path / 'p.png'}",
            *flags,
        ]
    )
    assert result.returncode == 2 and result.stderr.strip().splitlines()[-1].startswith(message), (
        result.stderr[-2000:]
    )
    assert not (tmp_path / "p.png").exists()


@pytest.mark.parametrize(
    "flag, message",
    [
        ("--env.image_size=-1", "error: --env.image_size=-1: must be >= 8 pixels"),
        ("--env.camera=nocam", "error: --env.camera=nocam: unknown camera; use one of topview, corner"),
        ("--env.task=not-a-task", "error: --env.task=not-a-task: unknown task; use a tabletop task"),
    ],
)
def test_lerobot_eval_refuses_a_bad_env_field_in_one_line(metaworld_checkpoint, tmp_path, flag, message):
    result = run_cli(
        [
            "lerobot-eval",
            f"--policy.path={metaworld_checkpoint['ckpt']}",
            "--env.type=flap_metaworld",
            flag,
            f"--output_dir={tmp_path / 'eval'}",
        ]
    )
    assert result.returncode == 1 and "Traceback" not in result.stderr, result.stderr[
        -2000:
    ]  # LeRobot's status
    assert result.stderr.strip().splitlines()[-1].startswith(message), result.stderr[-2000:]
