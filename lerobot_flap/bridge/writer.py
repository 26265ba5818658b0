"""Writing converted trajectories into a LeRobotDataset with LeRobot's own writer, one process's share.

The worker threads decode, resize and re-encode every frame (OpenCV releases the GIL) and count its pixel
values, one trajectory ahead of the main thread, which hands LeRobot the finished episode
(``LeRobotDataset.save_episode(episode_data=...)``: its own parquet writer, stats and metadata). Numeric
features keep LeRobot's statistics; the image features' come from the pixel counts (``frames.image_stats``).
"""

import json
import logging
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from lerobot.datasets import dataset_writer
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from ..data.episode_records import write_episode_records
from ..utils import interrupts_deferred
from .config import SKIPPED_FILE, ConvertBridgeConfig
from .frames import EpisodeImages
from .raw import BrokenTrajectory, Trajectory, read_trajectory


@contextmanager
def _image_stats_given(stats: dict[str, dict]):
    """Within, LeRobot's ``save_episode`` takes the image features' statistics from ``stats`` and
    computes only the others itself: LeRobot 0.6.1 offers no way to pass statistics computed elsewhere,
    so its writer's ``compute_episode_stats`` is swapped for the one call (the main thread's only)."""
    lerobots = dataset_writer.compute_episode_stats

    def compute_episode_stats(episode_data: dict, features: dict) -> dict:
        rest = {k: v for k, v in episode_data.items() if k not in stats}
        return {**lerobots(rest, features), **stats}

    dataset_writer.compute_episode_stats = compute_episode_stats
    try:
        yield
    finally:
        dataset_writer.compute_episode_stats = lerobots


def dataset_features(cameras: list[int], size: int) -> dict:
    feats = {
        f"observation.images.image_{k}": {
            "dtype": "image",
            "shape": (size, size, 3),
            "names": ["height", "width", "channels"],
        }
        for k in cameras
    }
    names = ["x", "y", "z", "roll", "pitch", "yaw", "gripper"]
    feats["observation.state"] = {"dtype": "float32", "shape": (7,), "names": names}
    feats["action"] = {"dtype": "float32", "shape": (7,), "names": [f"d{n}" for n in names[:6]] + ["gripper"]}
    feats["action_padded"] = {"dtype": "bool", "shape": (1,), "names": None}
    return feats


def save_episode(
    dataset: LeRobotDataset, traj: Trajectory, images: dict[str, list[dict]], stats: dict[str, dict]
) -> None:
    """Hand LeRobot one finished episode: the buffer ``add_frame`` would have built (``index`` and
    ``task_index`` are filled in by ``save_episode``), with its frames' statistics."""
    n = len(traj.states)
    padded = np.zeros((n, 1), bool)
    padded[-1] = True
    with _image_stats_given(stats):
        dataset.save_episode(
            episode_data={
                "size": n,
                "task": [traj.task] * n,
                "episode_index": dataset.meta.total_episodes,
                "index": [],
                "task_index": [],
                "frame_index": np.arange(n),
                "timestamp": np.arange(n, dtype=np.float32) / dataset.meta.fps,
                "observation.state": list(traj.states),
                "action": list(traj.actions),
                "action_padded": list(padded),
                **images,
            }
        )


def convert_part(
    cfg: ConvertBridgeConfig,
    raw_dir: Path,
    root: Path,
    todo: list[Path],
    cameras: list[int],
    records: list[dict],
    progress,
) -> dict[str, str]:
    """Append ``todo`` to the dataset at ``root`` (created unless it exists), after ``records``, its
    episodes so far. ``progress(episodes, skipped)`` is called after each trajectory. Interrupted, it keeps
    what is written. Returns the skipped trajectories with their reasons."""
    if (root / "meta" / "info.json").exists():
        dataset = LeRobotDataset.resume(cfg.repo_id, root=root)
    else:
        dataset = LeRobotDataset.create(
            cfg.repo_id,
            fps=cfg.fps,
            features=dataset_features(cameras, cfg.image_size),
            root=root,
            use_videos=False,
        )
    records = list(records)
    start = len(records)
    skipped: dict[str, str] = {}
    pool = ThreadPoolExecutor(max_workers=cfg.workers())

    def skip(traj_path: Path, e: Exception) -> None:
        source = str(traj_path.relative_to(raw_dir))
        skipped[source] = str(e)
        logging.warning(f"skipping {source}: {e}")
        progress(len(records) - start, len(skipped))

    def queued():
        """Parse each trajectory and queue its frames on the pool; broken ones are skipped and counted."""
        for traj_path in todo:
            try:
                traj = read_trajectory(traj_path, raw_dir)
            except BrokenTrajectory as e:
                skip(traj_path, e)
                continue
            yield traj, EpisodeImages(pool, traj, cameras, cfg.image_size, *cfg.encode_params())

    jobs = queued()
    inflight = []
    try:
        inflight.extend(job for job in [next(jobs, None)] if job is not None)
        while inflight:
            inflight.extend(job for job in [next(jobs, None)] if job is not None)  # the pool runs one ahead
            traj, images = inflight[0]
            try:
                frames, stats = images.result()
            except BrokenTrajectory as e:
                skip(traj.path, e)
            else:
                with interrupts_deferred():
                    save_episode(dataset, traj, frames, stats)
                    records.append(
                        {
                            "episode_index": len(records),
                            "scene": traj.scene,
                            "source": str(traj.path.relative_to(raw_dir)),
                            "task": traj.task,
                            "missing_cameras": [k for k in cameras if k not in traj.cameras],
                        }
                    )
                progress(len(records) - start, len(skipped))
            inflight.pop(0)
    except KeyboardInterrupt:
        logging.warning(f"Interrupted: keeping the {len(records)} converted episodes.")
        raise
    finally:
        with interrupts_deferred(reraise=False):
            for _, images in inflight:
                images.cancel()
            pool.shutdown(cancel_futures=True)
            dataset.finalize()
            write_episode_records(root, records)
            (root / SKIPPED_FILE).write_text(json.dumps(skipped))
    return skipped
