"""lerobot-eval end to end on flap_metaworld with a FLAP checkpoint, planner on (default) and off."""

import json

import pytest

from tests.helpers import run_cli


@pytest.mark.parametrize("planner", ["true", "false"])
def test_lerobot_eval_runs_flap_on_flap_metaworld(metaworld_checkpoint, tmp_path, planner):
    out = tmp_path / f"eval_{planner}"
    result = run_cli([
        "lerobot-eval", f"--policy.path={metaworld_checkpoint['ckpt']}", f"--policy.use_planner={planner}",
        "--policy.device=cpu", "--policy.planner.num_samples=128", "--env.type=flap_metaworld",
        "--env.task=drawer-open-v3", "--env.camera=corner3", "--env.episode_length=12",
        "--eval.n_episodes=2", "--eval.batch_size=2", f"--output_dir={out}",
    ])
    assert result.returncode == 0, result.stderr[-3000:]
    info = json.loads((out / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 2
    assert 0.0 <= info["overall"]["pc_success"] <= 100.0
