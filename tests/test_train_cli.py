"""The real lerobot-train console script on tiny datasets the tests build: discovery, checkpoints, bad
input."""

import json

import pytest
import torch
from lerobot.policies.factory import get_policy_class

from tests.helpers import SMALL_CLI, TOY_REPO, VENV_BIN, make_toy_dataset, run_cli


def _train(root, out, *extra, steps=30):
    return run_cli(
        [
            "lerobot-train",
            "--policy.type=flap",
            f"--dataset.repo_id={TOY_REPO}",
            f"--dataset.root={root}",
            f"--output_dir={out}",
            f"--steps={steps}",
            "--save_freq=1000",
            "--log_freq=10",
            "--policy.backbone.steps=12",
            *SMALL_CLI,
            *extra,
        ]
    )


def test_lerobot_train_discovers_flap_and_writes_a_loadable_checkpoint(toy_root, tmp_path):
    out = tmp_path / "run"
    result = _train(toy_root, out, "--policy.image_key=observation.images.image_1", "--num_workers=2")
    assert result.returncode == 0, result.stderr[-3000:]
    assert "FLAP feature cache" in result.stderr  # the latent stage ran from the cache
    assert "have at most affordance.dt=15 frames" in result.stderr  # the 12-frame episode
    ckpt = out / "checkpoints" / "last" / "pretrained_model"
    for name in [
        "config.json",
        "model.safetensors",
        "policy_preprocessor.json",
        "policy_postprocessor.json",
        "train_config.json",
    ]:
        assert (ckpt / name).exists(), name
    config = json.loads((ckpt / "config.json").read_text())
    assert config["type"] == "flap" and config["image_key"] == "observation.images.image_1"
    policy = get_policy_class("flap").from_pretrained(ckpt)
    assert int(policy.num_updates) == 30
    obs = {
        "observation.images.image_1": torch.rand(1, 3, 48, 48),
        "observation.images.goal": torch.rand(1, 3, 48, 48),
    }
    assert policy.select_action(obs).shape == (1, 2)


def test_the_cosine_lr_schedule_reaches_lerobot_train_and_its_checkpoint(toy_root, tmp_path):
    out = tmp_path / "run"
    result = _train(toy_root, out, "--policy.optimizer_lr_schedule=cosine", steps=20)
    assert result.returncode == 0, result.stderr[-3000:]
    state = json.loads((out / "checkpoints/last/training_state/scheduler_state.json").read_text())
    assert state["last_epoch"] == 20 and state["_last_lr"] == pytest.approx([0.0, 0.0])


def _assert_refused(result, out, *needles):
    """Refused before training, in one line (the last), with no traceback."""
    last = result.stderr.strip().splitlines()[-1]
    assert result.returncode != 0 and "Traceback" not in result.stderr, result.stderr[-3000:]
    for needle in needles:
        assert needle in last, result.stderr[-3000:]
    assert not (out / "checkpoints").exists()


def test_a_root_without_a_dataset_is_one_line(tmp_path):
    (tmp_path / "empty").mkdir()
    out = tmp_path / "run"
    result = _train(tmp_path / "empty", out, steps=2)
    _assert_refused(
        result,
        out,
        f"error: --dataset.root={tmp_path / 'empty'}: holds no LeRobotDataset (no meta/info.json)",
    )


def test_a_bad_policy_field_shows_flaps_own_message(toy_root, tmp_path):
    out = tmp_path / "run"
    result = _train(toy_root, out, "--policy.image_size=50", steps=2)
    _assert_refused(result, out, "--policy.image_size=50: must be a multiple of 4 and >= 8")


def test_missing_image_key_lists_the_available_ones(toy_root, tmp_path):
    out = tmp_path / "run"
    result = _train(toy_root, out, "--policy.image_key=observation.images.wrist", steps=2)
    _assert_refused(
        result, out, "observation.images.wrist", "observation.images.image_0", "observation.images.image_1"
    )


def test_non_image_key_is_refused(toy_root, tmp_path):
    out = tmp_path / "run"
    result = _train(toy_root, out, "--policy.image_key=observation.state", steps=2)
    _assert_refused(result, out, "not an image")


def test_nan_actions_are_rejected_with_the_episode(tmp_path):
    root = tmp_path / "nan"
    make_toy_dataset(root, repo_id=TOY_REPO, episode_lengths=(20, 20, 20), action_nan_episode=1)
    out = tmp_path / "run"
    result = _train(root, out, steps=2)
    _assert_refused(result, out, "NaN or infinite actions in episode(s) [1]")


def test_an_episode_subset_caches_only_its_frames_and_skips_a_nan_episode_outside_it(tmp_path):
    """``--dataset.episodes``: the feature cache encodes only the selected episodes' frames, and an excluded
    episode with NaN actions (exactly what the NaN error tells the user to do) no longer stops the run."""
    root = tmp_path / "nan"
    make_toy_dataset(root, repo_id=TOY_REPO, episode_lengths=(20, 20, 24), action_nan_episode=1)
    out = tmp_path / "run"
    result = _train(root, out, "--dataset.episodes=[0,2]", steps=16)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "44/44 [" in result.stderr and "/64 [" not in result.stderr  # FLAP feature cache: 20 + 24 frames
    assert (
        "normalizing with those of the 2 selected episodes" in result.stderr
    )  # LeRobot's stats hold the NaNs


def test_a_dataset_in_the_hub_cache_layout_trains_from_its_repo_id_alone(tmp_path):
    """A dataset under HF_LEROBOT_HOME/<repo_id> (where LeRobot keeps hub downloads): no --dataset.root."""
    home = tmp_path / "hf_lerobot"
    make_toy_dataset(home / "someone" / "toy", repo_id="someone/toy", episode_lengths=(20, 18))
    out = tmp_path / "run"
    result = run_cli(
        [
            "lerobot-train",
            "--policy.type=flap",
            "--dataset.repo_id=someone/toy",
            f"--output_dir={out}",
            "--steps=14",
            "--save_freq=1000",
            "--policy.backbone.steps=8",
            *SMALL_CLI,
        ],
        env={"HF_LEROBOT_HOME": str(home)},
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert (
        "FLAP feature cache" in result.stderr and (out / "checkpoints" / "last" / "pretrained_model").exists()
    )


@pytest.mark.parametrize("backend", ["torchcodec", "pyav"])
def test_a_video_dataset_trains_end_to_end_and_the_checkpoint_acts(tmp_path, backend):
    """Cameras stored as videos (LeRobot's default when recording): the backbone stage reads them through
    LeRobot's loader, the feature cache decodes each episode's video once, the latent stage decodes none."""
    root = tmp_path / "video"
    make_toy_dataset(root, repo_id=TOY_REPO, episode_lengths=(20, 13, 17), video=True)
    out = tmp_path / "run"
    result = _train(root, out, f"--dataset.video_backend={backend}", steps=20)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "50/50 [" in result.stderr  # FLAP feature cache: every frame of the three episodes
    policy = get_policy_class("flap").from_pretrained(out / "checkpoints" / "last" / "pretrained_model")
    obs = {
        "observation.images.image_0": torch.rand(1, 3, 48, 48),
        "observation.images.goal": torch.rand(1, 3, 48, 48),
    }
    assert policy.select_action(obs).shape == (1, 2)


def test_accelerate_two_processes(toy_root, tmp_path):
    """``accelerate launch --multi_gpu --num_processes 2 lerobot-train --policy.device=cpu`` (two CPU
    processes over gloo; ``--cpu`` alone starts one): DDP through both stages, the cache checked identical on
    both ranks, pi's moving average kept, a loadable checkpoint."""
    out = tmp_path / "ddp"
    result = run_cli(
        [
            "accelerate",
            "launch",
            "--multi_gpu",
            "--num_processes",
            "2",
            "--num_machines",
            "1",
            "--mixed_precision",
            "no",
            "--dynamo_backend",
            "no",
            str(VENV_BIN / "lerobot-train"),
            "--policy.type=flap",
            f"--dataset.repo_id={TOY_REPO}",
            f"--dataset.root={toy_root}",
            f"--output_dir={out}",
            "--steps=24",
            "--save_freq=1000",
            "--policy.backbone.steps=10",
            "--policy.iql.actor_ema=0.9",
            *SMALL_CLI,
            "--batch_size=8",
        ]
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert "Effective batch size: 8 x 2 = 16" in result.stdout + result.stderr
    policy = get_policy_class("flap").from_pretrained(out / "checkpoints" / "last" / "pretrained_model")
    assert int(policy.num_updates) == 24
    assert policy.encoder.input_std.ne(1).any()  # fitted at the stage switch
    assert int(policy.num_planner_frames) > 0  # planner.snap's frames, kept on both ranks at the stage switch
    pi, average = policy.actor.state_dict(), policy.actor_ema.state_dict()  # averaged after each DDP step
    assert all(v.isfinite().all() for v in average.values())
    assert any(not torch.equal(v, pi[k]) for k, v in average.items())
