"""lerobot-flap-collect in a subprocess: counts, holdout, metadata, interruption and resume, bad input."""

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_flap.data.episode_records import select_episodes
from tests.helpers import run_cli, terminate_when

ARGS = [
    "--tasks=[drawer-open-v3,reach-v3]",
    "--cameras=[corner,corner3]",
    "--holdout=[drawer-open-v3@corner3]",
    "--episode_length=30",
    "--image_size=48",
    "--seed=0",
]


def test_collects_the_planned_pairs_with_metadata(tmp_path):
    root = tmp_path / "broad"
    result = run_cli(
        [
            "lerobot-flap-collect",
            "--repo_id=local/broad",
            f"--root={root}",
            "--episodes_per_pair=2",
            "--randomize_viewpoint=true",
            "--num_viewpoints=3",
            *ARGS,
        ]
    )
    assert result.returncode == 0, result.stderr[-3000:]
    ds = LeRobotDataset("local/broad", root=root)
    assert ds.num_episodes == 6 and ds.num_frames == 180  # 3 pairs x 2 episodes x 30 frames
    assert ds.features["observation.images.image"]["dtype"] == "image"
    assert ds[0]["observation.images.image"].shape == (3, 48, 48)
    records = [json.loads(line) for line in (root / "meta" / "flap_episodes.jsonl").read_text().splitlines()]
    pairs = {(r["task"], r["camera"]) for r in records}
    assert pairs == {("drawer-open-v3", "corner"), ("reach-v3", "corner"), ("reach-v3", "corner3")}
    assert select_episodes(root, camera="corner3") == [
        r["episode_index"] for r in records if r["camera"] == "corner3"
    ]
    for r in records:
        assert ds.meta.episodes["tasks"][r["episode_index"]] == [r["task"]]
        assert r["viewpoint"] in (-1, 0, 1)  # each episode's camera pose, for select_episodes
    assert "Collecting" in result.stderr and "frame/s" in result.stderr
    assert "Map:" not in result.stderr  # one progress bar: not also a `datasets` bar per saved episode
    # Know your data: whether, and when, the noisy expert succeeded, per episode and per task. Drawer-open
    # needs about 86 expert steps, so 30-step episodes never show its end, and the collector says so.
    for r in records:
        assert r["success_step"] is None or 1 <= r["success_step"] <= 30
    summary = json.loads((root / "meta" / "flap_collection_summary.json").read_text())
    assert summary["drawer-open-v3"] == {
        "episodes": 2,
        "solved": 0,
        "episode_length": 30,
        "median_success_step": None,
        "max_success_step": None,
    }
    assert summary["reach-v3"]["episodes"] == 4
    assert "drawer-open-v3: the noisy expert solved 0/2 episodes within 30 steps" in result.stdout
    assert "lengthen --episode_length" in result.stderr


def test_randomized_looks_include_the_one_evaluation_shows():
    """lerobot-eval shows MetaWorld's own look (appearance=-1) unless told otherwise: broad data with
    randomized looks must contain it."""
    from lerobot_flap.collect import CollectConfig, plan_episodes

    plan = plan_episodes(
        CollectConfig(
            root="unused",
            tasks=["reach-v3"],
            cameras=["corner"],
            episodes_per_pair=80,
            randomize_appearance=True,
            num_appearances=4,
        )
    )
    assert {spec["appearance"] for spec in plan} == {-1, 0, 1, 2}


def test_randomized_viewpoints_include_the_evaluation_camera_and_keep_the_rest_of_the_plan():
    """lerobot-eval uses the camera where MetaWorld mounts it (viewpoint=-1) unless told otherwise, so data
    with moved cameras must contain it; and turning the option on re-draws nothing else (same seeds, noise,
    looks), so the two datasets differ only in the camera poses."""
    from lerobot_flap.collect import CollectConfig, plan_episodes

    base = dict(root="unused", tasks=["reach-v3", "push-v3"], cameras=["corner"], episodes_per_pair=40)
    plain = plan_episodes(CollectConfig(**base))
    moved = plan_episodes(CollectConfig(**base, randomize_viewpoint=True, num_viewpoints=4))
    assert {spec.pop("viewpoint") for spec in moved} == {-1, 0, 1, 2}
    assert "viewpoint" not in plain[0]
    assert moved == plain


def test_episodes_per_task_adds_episodes_to_one_task_and_keeps_the_rest_of_the_plan():
    """More push demonstrations without re-drawing the others: the plan without the override is the start
    of the plan with it, and each task gets its own count."""
    from lerobot_flap.collect import CollectConfig, plan_episodes

    base = dict(root="unused", tasks=["drawer-open-v3", "push-v3"], cameras=["corner", "corner3"])
    plain = plan_episodes(CollectConfig(**base, episodes_per_pair=2))
    more = plan_episodes(CollectConfig(**base, episodes_per_pair=2, episodes_per_task={"push-v3": 5}))
    assert more[: len(plain)] == plain
    assert [s["task"] for s in more].count("drawer-open-v3") == 4  # 2 a camera
    assert [s["task"] for s in more].count("push-v3") == 10
    assert len({s["seed"] for s in more}) == len(more)


def _frames(root) -> dict[str, np.ndarray]:
    table = LeRobotDataset("local/broad", root=root).hf_dataset.with_format("numpy")
    return {key: np.stack(table[key]) for key in ("observation.images.image", "observation.state", "action")}


def test_parallel_rollouts_write_the_same_dataset(tmp_path):
    """--num_processes rolls episodes out in other processes; this one writes them in the plan's order: the
    frames, actions, states and records are those of a one-process run, byte for byte."""
    runs = {}
    for n in (1, 2):
        root = tmp_path / f"p{n}"
        cmd = ["lerobot-flap-collect", "--repo_id=local/broad", f"--root={root}", "--episodes_per_pair=2"]
        result = run_cli([*cmd, *ARGS, f"--num_processes={n}"])
        assert result.returncode == 0, result.stderr[-3000:]
        runs[n] = root
    for key, serial in _frames(runs[1]).items():
        np.testing.assert_array_equal(_frames(runs[2])[key], serial, err_msg=key)
    records = [(root / "meta" / "flap_episodes.jsonl").read_text() for root in runs.values()]
    assert records[0] == records[1] and len(records[0].splitlines()) == 6


def _workers(marker: str) -> set[int]:
    """Live multiprocessing children (spawned rollout processes) whose environment holds ``marker``: the
    collector's own, not those of a test running beside this one."""
    found = subprocess.run(["pgrep", "-f", "multiprocessing.spawn"], capture_output=True, text=True)
    pids = set()
    for pid in map(int, found.stdout.split()):
        try:
            if marker.encode() in Path(f"/proc/{pid}/environ").read_bytes():
                pids.add(pid)
        except OSError:  # gone meanwhile, or not ours to read
            pass
    return pids


@pytest.mark.parametrize("num_processes", [1, 2])
def test_interrupted_run_is_valid_and_resumes_to_the_same_plan(tmp_path, num_processes):
    root = tmp_path / "broad"
    marker = f"FLAP_TEST_RUN={tmp_path}"
    killed = terminate_when(
        [
            "lerobot-flap-collect",
            "--repo_id=local/broad",
            f"--root={root}",
            "--episodes_per_pair=4",
            *ARGS,
            f"--num_processes={num_processes}",
        ],
        tmp_path / "log.txt",
        "episodes=3/",
        env={"FLAP_TEST_RUN": str(tmp_path)},
    )
    assert killed.returncode == 143 and "--resume=true" in killed.stdout, killed.stdout[
        -2000:
    ]  # not a finished run
    assert not _workers(marker)  # the rollout processes stopped with it
    partial = LeRobotDataset("local/broad", root=root)
    n = partial.num_episodes
    assert 3 <= n < 12
    assert partial.num_frames == 30 * n
    assert len(select_episodes(root)) == n
    partial[partial.num_frames - 1]  # the last frame loads

    refused = run_cli(
        ["lerobot-flap-collect", "--repo_id=local/broad", f"--root={root}", "--episodes_per_pair=4", *ARGS]
    )
    assert refused.returncode == 2 and "--resume=true" in refused.stderr
    # Resuming checks the plan: another seed or episode count would append episodes of a different plan.
    for changed, name in (("--seed=1", "--seed=1"), ("--episodes_per_pair=5", "--episodes_per_pair=5")):
        other = run_cli(
            [
                "lerobot-flap-collect",
                "--repo_id=local/broad",
                f"--root={root}",
                "--episodes_per_pair=4",
                "--resume=true",
                *ARGS,
                changed,
            ]
        )
        last = other.stderr.strip().splitlines()[-1]
        assert other.returncode == 2 and last.startswith(f"error: {name}: the collection at"), other.stderr[
            -2000:
        ]
        assert LeRobotDataset("local/broad", root=root).num_episodes == n  # untouched

    resumed = run_cli(
        [
            "lerobot-flap-collect",
            "--repo_id=local/broad",
            f"--root={root}",
            "--episodes_per_pair=4",
            "--resume=true",
            *ARGS,
        ]
    )
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    full = LeRobotDataset("local/broad", root=root)
    assert full.num_episodes == 12 and full.num_frames == 360
    from lerobot_flap.collect import CollectConfig, plan_episodes

    plan = plan_episodes(
        CollectConfig(
            root=root,
            tasks=["drawer-open-v3", "reach-v3"],
            cameras=["corner", "corner3"],
            holdout=["drawer-open-v3@corner3"],
            episodes_per_pair=4,
            seed=0,
        )
    )
    records = [json.loads(line) for line in (root / "meta" / "flap_episodes.jsonl").read_text().splitlines()]
    assert [{k: r[k] for k in plan[0]} for r in records] == plan


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--tasks=[open-the-door]"], "error: --tasks=open-the-door: unknown task"),
        (["--cameras=[side]"], "error: --cameras=side: unknown camera"),
        (["--holdout=[push-v3@corner9]"], "error: --holdout=push-v3@corner9: matches no (task, camera) pair"),
        (
            ["--holdout=[drawer-open-v3@corner,drawer-open-v3@corner3,reach-v3@corner,reach-v3@corner3]"],
            "error: --holdout=[drawer-open-v3@corner,drawer-open-v3@corner3,reach-v3@corner,"
            "reach-v3@corner3]: holds out every (task, camera) pair: nothing would be collected",
        ),
        (["--image_size=0"], "error: --image_size=0: must be >= 8"),
        (
            ["--episodes_per_task={push-v3: 3}"],
            "error: --episodes_per_task=push-v3: is not among --tasks=[drawer-open-v3,reach-v3]",
        ),
        (["--resume=true"], "error: --resume=true: there is no dataset at --root="),
        (["--num_processes=0"], "error: --num_processes=0: must be >= 1"),
    ],
)
def test_bad_input_is_refused_before_any_work(tmp_path, extra, message):
    """One line, the last, naming the flag; exit status 2; nothing written."""
    root = tmp_path / "broad"
    result = run_cli(["lerobot-flap-collect", f"--root={root}", "--episodes_per_pair=1", *ARGS, *extra])
    assert result.returncode == 2 and result.stderr.strip().splitlines()[-1].startswith(message), (
        result.stderr[-2000:]
    )
    assert "Traceback" not in result.stderr
    assert not root.exists()


def test_an_empty_root_made_with_mkdir_is_a_fresh_start(tmp_path):
    root = tmp_path / "broad"
    root.mkdir()
    result = run_cli(
        [
            "lerobot-flap-collect",
            f"--root={root}",
            "--episodes_per_pair=1",
            "--tasks=[reach-v3]",
            "--cameras=[corner]",
            "--episode_length=10",
        ]
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert LeRobotDataset("local/mw_broad", root=root).num_episodes == 1
