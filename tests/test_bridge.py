"""lerobot-flap-convert-bridge on synthetic raw trees, and lerobot-train on the result at 128 px."""

import json
import shutil

import cv2
import numpy as np
import pandas as pd
import pytest
import torch
from lerobot.datasets.compute_stats import compute_episode_stats
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_flap.bridge import ConvertBridgeConfig, convert
from lerobot_flap.bridge.frames import decode, jpeg_scale
from lerobot_flap.bridge.synthetic import make_raw_bridge, write_traj
from lerobot_flap.data.episode_records import select_episodes
from lerobot_flap.errors import UsageError
from tests.helpers import SMALL_CLI, run_cli, terminate_when


@pytest.fixture(scope="module")
def converted(tmp_path_factory):
    base = tmp_path_factory.mktemp("bridge")
    expected = make_raw_bridge(base / "raw")
    result = run_cli(
        [
            "lerobot-flap-convert-bridge",
            f"--raw_dir={base / 'raw'}",
            "--repo_id=local/bridge",
            f"--root={base / 'ds'}",
            "--image_size=64",
        ]
    )
    assert result.returncode == 0, result.stderr[-3000:]
    return base, expected, result


def test_counts_cameras_tasks_and_fps(converted):
    base, expected, result = converted
    ds = LeRobotDataset("local/bridge", root=base / "ds")
    assert ds.num_episodes == expected["episodes"] and ds.num_frames == expected["frames"]
    assert ds.fps == 5
    assert ds.meta.camera_keys == ["observation.images.image_0", "observation.images.image_1"]
    assert ds[0]["observation.images.image_0"].shape == (3, 64, 64)
    tasks = [ds.meta.episodes["tasks"][e][0] for e in range(ds.num_episodes)]
    assert tasks == expected["tasks"]
    assert "skipped 2 broken" in result.stdout
    assert "im_3.jpg" in result.stdout and "policy_out.pkl does not load" in result.stdout
    assert "Converting" in result.stderr and "Map:" not in result.stderr  # one progress bar


def test_state_action_alignment_and_the_padded_final_frame(converted):
    base, _, _ = converted
    ds = LeRobotDataset("local/bridge", root=base / "ds")
    eps = ds.meta.episodes
    for e in range(ds.num_episodes):
        start, end = int(eps["dataset_from_index"][e]), int(eps["dataset_to_index"][e])
        for i in range(start, end):
            frame = ds[i]
            t = i - start
            assert frame["observation.state"][0].item() == pytest.approx(t)  # state t
            if i < end - 1:
                assert frame["action"][0].item() == pytest.approx(t + 0.5)  # pairs with action t
                assert not frame["action_padded"].item()
            else:
                assert frame["action_padded"].item() and np.allclose(frame["action"].numpy(), 0)


def test_missing_camera_and_scene_records(converted):
    base, _, _ = converted
    records = [json.loads(x) for x in (base / "ds" / "meta" / "flap_episodes.jsonl").read_text().splitlines()]
    by_source = {r["source"].split("/raw/")[1]: r for r in records if r["scene"] == "toykitchen2"}
    assert by_source["traj_group0/traj2"]["missing_cameras"] == [1]
    ds = LeRobotDataset("local/bridge", root=base / "ds")
    ep = records.index(by_source["traj_group0/traj2"])
    start = int(ds.meta.episodes["dataset_from_index"][ep])
    assert ds[start]["observation.images.image_1"].abs().sum() == 0  # black frames for the missing camera
    assert len(select_episodes(base / "ds", scene="toykitchen2")) == 3


def test_scene_filter_and_resume(tmp_path):
    make_raw_bridge(tmp_path / "raw")
    cfg = ConvertBridgeConfig(
        raw_dir=tmp_path / "raw", root=tmp_path / "ds", image_size=32, scenes=["toykitchen2"]
    )
    assert convert(cfg)["episodes"] == 3
    with pytest.raises(UsageError, match="--resume=true"):
        convert(cfg)
    # a resumed run over the whole tree adds only what is missing
    cfg_all = ConvertBridgeConfig(raw_dir=tmp_path / "raw", root=tmp_path / "ds", image_size=32, resume=True)
    summary = convert(cfg_all)
    assert summary["episodes"] == 4 and summary["frames"] == 22
    with pytest.raises(UsageError, match="match no scene"):
        convert(
            ConvertBridgeConfig(raw_dir=tmp_path / "raw", root=tmp_path / "other", scenes=["toykitchen9"])
        )


def test_a_conversion_that_converts_nothing_fails_and_leaves_nothing(tmp_path):
    """Every trajectory broken: exit status 1 with the reasons, and no folder that blocks the next attempt."""
    group = tmp_path / "raw" / "toykitchen2" / "put_cup" / "2022-01-01" / "raw" / "traj_group0"
    for i in range(2):
        write_traj(group / f"traj{i}", length=5, corrupt_pickle=True)
    result = run_cli(
        [
            "lerobot-flap-convert-bridge",
            f"--raw_dir={tmp_path / 'raw'}",
            f"--root={tmp_path / 'ds'}",
            "--image_size=32",
        ]
    )
    assert result.returncode == 1, result.stderr[-2000:]
    assert "error: none of the 2 trajectories" in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "ds").exists()
    empty = tmp_path / "made_with_mkdir"
    empty.mkdir()
    refused = run_cli(["lerobot-flap-convert-bridge", f"--raw_dir={tmp_path / 'nothing'}", f"--root={empty}"])
    assert refused.returncode == 2 and refused.stderr.strip().endswith("is not a folder"), refused.stderr[
        -2000:
    ]
    assert empty.exists()  # a refused run removes nothing


def test_image_statistics_are_lerobots_over_the_stored_frames(tmp_path):
    """The converter counts pixels instead of letting LeRobot re-read every frame: the statistics must be
    those LeRobot computes over the stored frames (png: stored exactly as counted)."""
    group = tmp_path / "raw" / "toykitchen2" / "put_cup" / "2022-01-01" / "raw" / "traj_group0"
    for i, length in enumerate((9, 6)):
        write_traj(group / f"traj{i}", length=length, cameras=(0, 1), seed=i, textured=True)
    shutil.rmtree(group / "traj1" / "images1")  # black frames for camera 1 in episode 1
    convert(
        ConvertBridgeConfig(raw_dir=tmp_path / "raw", root=tmp_path / "ds", image_size=32, image_format="png")
    )
    ds = LeRobotDataset("local/bridge", root=tmp_path / "ds")
    episodes = pd.concat(
        pd.read_parquet(f) for f in sorted((tmp_path / "ds" / "meta" / "episodes").rglob("*.parquet"))
    )

    def stored(e: int, key: str, name: str) -> np.ndarray:
        return np.array(episodes[f"stats/{key}/{name}"].iloc[e].tolist(), dtype=np.float64).squeeze(-1)

    for e in range(ds.num_episodes):
        start, end = (
            int(ds.meta.episodes["dataset_from_index"][e]),
            int(ds.meta.episodes["dataset_to_index"][e]),
        )
        for key in ds.meta.camera_keys:
            frames = np.stack(
                [(ds[i][key].numpy() * 255).round().astype(np.uint8) for i in range(start, end)]
            )
            paths = [str(tmp_path / f"{e}_{key}_{i}.png") for i in range(len(frames))]
            for path, frame in zip(paths, frames, strict=True):
                cv2.imwrite(path, cv2.cvtColor(frame.transpose(1, 2, 0), cv2.COLOR_RGB2BGR))
            want = compute_episode_stats({key: paths}, {key: ds.meta.features[key]})[key]
            # LeRobot bins the quantiles and takes the std in float32 from the mean of squares; ours are exact
            tolerance = {"std": 5e-4, **{q: 1e-3 for q in want if q.startswith("q")}}
            for name, value in want.items():
                np.testing.assert_allclose(
                    stored(e, key, name).reshape(np.shape(value)),
                    value,
                    atol=tolerance.get(name, 1e-6),
                    err_msg=f"{e} {key} {name}",
                )
            exact_std = (frames / 255.0).std(axis=(0, 2, 3))
            np.testing.assert_allclose(stored(e, key, "std").ravel(), exact_std, atol=1e-6)
    assert np.all(stored(1, "observation.images.image_1", "max") == 0)  # the black frames
    assert np.all(stored(0, "observation.images.image_1", "std") > 0.02)  # textured


def test_jpegs_decode_at_a_reduced_scale_only_while_that_stays_a_downsampling(tmp_path):
    assert jpeg_scale(640, 480, 256) == 1 and jpeg_scale(640, 480, 128) == 2 and jpeg_scale(640, 480, 48) == 8
    assert jpeg_scale(64, 48, 128) == 1
    image = cv2.GaussianBlur(
        np.random.default_rng(0).integers(0, 256, (480, 640, 3), dtype=np.uint8), (0, 0), 3
    )
    cv2.imwrite(str(tmp_path / "im.jpg"), image)
    full, reduced = decode(tmp_path / "im.jpg", 128), decode(tmp_path / "im.jpg", 128, scale=2)
    assert reduced.shape == full.shape == (128, 128, 3)
    assert np.abs(full.astype(int) - reduced).mean() < 1.0  # within a grey level of the full decode


def test_killed_conversion_is_valid_and_resumes_to_the_uninterrupted_result(tmp_path):
    group = tmp_path / "raw" / "toykitchen2" / "put_cup" / "2022-01-01" / "raw" / "traj_group0"
    for i in range(24):
        write_traj(group / f"traj{i:02d}", length=12, cameras=(0, 1), seed=i)
    args = [f"--raw_dir={tmp_path / 'raw'}", "--repo_id=local/b", "--image_size=64"]
    reference = run_cli(["lerobot-flap-convert-bridge", *args, f"--root={tmp_path / 'ref'}"])
    assert reference.returncode == 0, reference.stderr[-3000:]

    killed = terminate_when(
        ["lerobot-flap-convert-bridge", *args, f"--root={tmp_path / 'ds'}"],
        tmp_path / "log.txt",
        "episodes=3,",
    )
    output = killed.stdout
    assert killed.returncode == 143 and "--resume=true" in output, output[-2000:]
    partial = LeRobotDataset("local/b", root=tmp_path / "ds")
    n = partial.num_episodes
    assert 3 <= n < 24 and partial.num_frames == 12 * n, output[-2000:]
    partial[partial.num_frames - 1]  # the last frame loads
    assert len(select_episodes(tmp_path / "ds")) == n
    assert not (tmp_path / "ds" / "images").exists() or not any((tmp_path / "ds" / "images").rglob("*.jpg"))

    resumed = run_cli(["lerobot-flap-convert-bridge", *args, f"--root={tmp_path / 'ds'}", "--resume=true"])
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    a, b = LeRobotDataset("local/b", root=tmp_path / "ref"), LeRobotDataset("local/b", root=tmp_path / "ds")
    assert a.num_episodes == b.num_episodes == 24 and a.num_frames == b.num_frames
    for i in (0, 12 * n - 1, 12 * n, a.num_frames - 1):  # around the interruption and at the end
        x, y = a[i], b[i]
        for key in (
            "observation.images.image_0",
            "observation.images.image_1",
            "observation.state",
            "action",
        ):
            assert torch.equal(x[key], y[key]), (i, key)
    ref_records = (tmp_path / "ref" / "meta" / "flap_episodes.jsonl").read_text()
    assert (tmp_path / "ds" / "meta" / "flap_episodes.jsonl").read_text() == ref_records


def test_killed_two_process_conversion_merges_what_is_done_and_resumes(tmp_path):
    group = tmp_path / "raw" / "toykitchen2" / "put_cup" / "2022-01-01" / "raw" / "traj_group0"
    for i in range(40):
        write_traj(group / f"traj{i:02d}", length=12, cameras=(0,), seed=i)
    args = [
        f"--raw_dir={tmp_path / 'raw'}",
        "--repo_id=local/b",
        "--image_size=64",
        f"--root={tmp_path / 'ds'}",
        "--num_processes=2",
        "--num_workers=1",
    ]
    killed = terminate_when(
        ["lerobot-flap-convert-bridge", *args], tmp_path / "log.txt", r"\| ([6-9]|[12]\d)/40 \["
    )
    output = killed.stdout
    assert killed.returncode == 143, output[-2000:]
    partial = LeRobotDataset("local/b", root=tmp_path / "ds")
    n = partial.num_episodes
    assert 2 <= n < 40 and partial.num_frames == 12 * n, output[-2000:]
    partial[partial.num_frames - 1]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds", "log.txt", "raw"]  # shares merged, removed

    resumed = run_cli(["lerobot-flap-convert-bridge", *args, "--resume=true"])
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    final = LeRobotDataset("local/b", root=tmp_path / "ds")
    records = [
        json.loads(line)
        for line in (tmp_path / "ds" / "meta" / "flap_episodes.jsonl").read_text().splitlines()
    ]
    assert final.num_episodes == len(records) == len({r["source"] for r in records}) == 40
    assert [r["episode_index"] for r in records] == list(range(40))
    for (
        r
    ) in records:  # each episode holds its own trajectory: state x encodes the step, actions differ by seed
        start = int(final.meta.episodes["dataset_from_index"][r["episode_index"]])
        assert final[start]["task"] == r["task"] and final[start + 11]["observation.state"][0] == 11


def test_two_processes_write_the_same_dataset_as_one(converted, tmp_path):
    base, _, _ = converted
    result = run_cli(
        [
            "lerobot-flap-convert-bridge",
            f"--raw_dir={base / 'raw'}",
            "--repo_id=local/bridge",
            f"--root={tmp_path / 'ds'}",
            "--image_size=64",
            "--num_processes=2",
            "--num_workers=1",
        ]
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert "skipped 2 broken ones" in result.stdout
    one, two = (
        LeRobotDataset("local/bridge", root=base / "ds"),
        LeRobotDataset("local/bridge", root=tmp_path / "ds"),
    )
    assert one.num_episodes == two.num_episodes and one.num_frames == two.num_frames
    for i in range(one.num_frames):
        a, b = one[i], two[i]
        for key, value in a.items():
            assert torch.equal(value, b[key]) if torch.is_tensor(value) else value == b[key], (i, key)
    assert (tmp_path / "ds" / "meta" / "flap_episodes.jsonl").read_text() == (
        base / "ds" / "meta" / "flap_episodes.jsonl"
    ).read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds"]  # no share or merge folders left


def test_lerobot_train_on_converted_bridge_at_128px(converted, tmp_path):
    base, _, _ = converted
    out = tmp_path / "run"
    result = run_cli(
        [
            "lerobot-train",
            "--policy.type=flap",
            "--dataset.repo_id=local/bridge",
            f"--dataset.root={base / 'ds'}",
            f"--output_dir={out}",
            "--steps=8",
            "--save_freq=1000",
            "--policy.image_size=128",
            "--policy.image_key=observation.images.image_1",
            "--policy.backbone.steps=4",
            "--policy.affordance.dt=3",
            *SMALL_CLI,
            "--batch_size=4",
        ]
    )
    assert result.returncode == 0, result.stderr[-3000:]
    config = json.loads((out / "checkpoints" / "last" / "pretrained_model" / "config.json").read_text())
    assert config["image_size"] == 128 and config["output_features"]["action"]["shape"] == [7]


def test_offline_diagnostics_on_held_out_bridge_episodes(converted, tmp_path):
    base, _, _ = converted
    out = tmp_path / "run"
    trained = run_cli(
        [
            "lerobot-train",
            "--policy.type=flap",
            "--dataset.repo_id=local/bridge",
            f"--dataset.root={base / 'ds'}",
            f"--output_dir={out}",
            "--steps=10",
            "--save_freq=1000",
            "--policy.image_size=48",
            "--policy.backbone.steps=4",
            *SMALL_CLI,
            "--batch_size=4",
            "--policy.affordance.dt=3",
        ]
    )
    assert trained.returncode == 0, trained.stderr[-3000:]
    fig = tmp_path / "diag.png"
    result = run_cli(
        [
            "lerobot-flap-diagnose",
            f"--policy.path={out / 'checkpoints/last/pretrained_model'}",
            "--dataset.repo_id=local/bridge",
            f"--dataset.root={base / 'ds'}",
            "--episodes=[2,3]",
            f"--output={fig}",
            "--policy.device=cpu",
        ]
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert fig.stat().st_size > 10_000
    rows = [line for line in result.stdout.splitlines() if line.strip().startswith(("2 |", "3 |"))]
    assert len(rows) == 2
    assert "distance shrinks toward the goal in" in result.stdout


def test_a_lerobot_format_bridge_copy_with_an_8d_state_and_four_cameras_trains(tmp_path):
    """Bridge copies in LeRobot format differ in camera keys and state size: image_key picks the camera and
    the 8-d state is accepted and ignored by the image-only policy."""
    from tests.helpers import TOY_REPO, make_toy_dataset

    root = tmp_path / "copy"
    make_toy_dataset(
        root, repo_id=TOY_REPO, episode_lengths=(12, 10), n_cameras=4, state_dim=8, image_size=64
    )
    out = tmp_path / "run"
    result = run_cli(
        [
            "lerobot-train",
            "--policy.type=flap",
            f"--dataset.repo_id={TOY_REPO}",
            f"--dataset.root={root}",
            f"--output_dir={out}",
            "--steps=6",
            "--save_freq=1000",
            "--policy.image_size=128",
            "--policy.image_key=observation.images.image_2",
            "--policy.backbone.steps=3",
            *SMALL_CLI,
            "--batch_size=4",
            "--policy.affordance.dt=3",
        ]
    )
    assert result.returncode == 0, result.stderr[-3000:]
    config = json.loads((out / "checkpoints" / "last" / "pretrained_model" / "config.json").read_text())
    assert config["input_features"]["observation.state"]["shape"] == [8]
    assert config["image_key"] == "observation.images.image_2"


def test_video_conversion_writes_lerobot_video_features_with_the_same_frames(converted, tmp_path):
    """``--video=true``: the cameras as LeRobot video features (LeRobot's encoder), the same episodes, records
    and (up to codec loss) frames as the image conversion, and no staging folder left."""
    base, expected, _ = converted
    result = run_cli(
        [
            "lerobot-flap-convert-bridge",
            f"--raw_dir={base / 'raw'}",
            "--repo_id=local/bridge",
            f"--root={tmp_path / 'ds'}",
            "--image_size=64",
            "--video=true",
        ]
    )
    assert result.returncode == 0, result.stderr[-3000:]
    video, images = (
        LeRobotDataset("local/bridge", root=tmp_path / "ds"),
        LeRobotDataset("local/bridge", root=base / "ds"),
    )
    assert video.meta.video_keys == ["observation.images.image_0", "observation.images.image_1"]
    assert video.num_episodes == images.num_episodes == expected["episodes"]
    assert video.num_frames == images.num_frames
    for i in (0, video.num_frames - 1):
        a, b = video[i]["observation.images.image_0"], images[i]["observation.images.image_0"]
        assert a.shape == b.shape == (3, 64, 64) and (a - b).abs().mean() < 0.05
    assert (tmp_path / "ds" / "meta" / "flap_episodes.jsonl").read_text() == (
        base / "ds" / "meta" / "flap_episodes.jsonl"
    ).read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds"]
