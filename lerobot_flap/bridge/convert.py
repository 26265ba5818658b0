"""Raw BridgeData V2 trajectories to a LeRobotDataset v3 (``lerobot-flap-convert-bridge``).

Written: ``observation.images.image_k`` for the cameras found (camera 0 is required), ``observation.state``
(7), ``action`` (7), ``action_padded`` (1, bool), fps 5, the task from ``lang.txt`` (first line; lines with
"confidence" dropped) or the task folder's name. A trajectory missing one of the dataset's cameras gets black
frames for it (recorded in ``missing_cameras``); broken trajectories (no camera 0, missing images, unreadable
pickles, inconsistent lengths) are skipped with a warning and counted. ``meta/flap_episodes.jsonl`` records
each episode's scene, source folder and missing cameras, so the paper's Target-Data ablation can select toy
kitchen 2 (``select_episodes(root, scene="toykitchen2")``).

The package, in the order the data flows: ``raw`` (the format), ``frames`` (decode, resize, re-encode, pixel
statistics), ``writer`` (LeRobot's writer, one process), ``parallel`` (processes and the merge), and here the
checks and the conversion as a whole.
"""

import logging
import shutil
from dataclasses import replace
from pathlib import Path

from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from tqdm import tqdm

from ..data.episode_records import EPISODES_FILE, read_episode_records
from ..errors import RunFailed, check, check_dataset_output
from .config import SKIPPED_FILE, ConvertBridgeConfig
from .parallel import convert_in_parts
from .raw import MAX_CAMERAS, find_trajectories, scene_of
from .writer import convert_part


def convert(cfg: ConvertBridgeConfig) -> dict:
    """Convert the raw tree (or what a resumed run still lacks); returns a summary."""
    if cfg.video:
        return _convert_to_video(cfg)
    raw_dir, root, trajs = _check(cfg)
    cameras = sorted({k for t in trajs for k in range(MAX_CAMERAS) if (t / f"images{k}").is_dir()})
    records: list[dict] = []
    if cfg.resume:
        meta = LeRobotDatasetMetadata(cfg.repo_id, root=root)
        cameras = sorted(int(k.rsplit("_", 1)[1]) for k in meta.camera_keys)
        size = meta.features[meta.camera_keys[0]]["shape"][0]
        check(
            size == cfg.image_size,
            "image_size",
            cfg.image_size,
            f"the dataset at {root} holds {size} px frames; pass --image_size={size} to resume it",
        )
        records = read_episode_records(root, missing_ok=True)[: meta.total_episodes]
    done = {r["source"] for r in records}
    todo = [t for t in trajs if str(t.relative_to(raw_dir)) not in done]
    bar = tqdm(
        total=len(trajs), initial=len(trajs) - len(todo), desc="Converting", unit="traj", dynamic_ncols=True
    )
    try:
        if cfg.num_processes > 1 and len(todo) > 1:
            skipped = convert_in_parts(cfg, raw_dir, root, todo, cameras, records, bar)
        else:

            def progress(episodes: int, skipped: int) -> None:
                bar.update(1)
                bar.set_postfix(episodes=len(records) + episodes, skipped=skipped)

            skipped = convert_part(cfg, raw_dir, root, todo, cameras, records, progress)
    finally:
        bar.close()
        if not cfg.resume and not read_episode_records(
            root, missing_ok=True
        ):  # nothing converted: leave nothing that blocks the next attempt
            shutil.rmtree(root, ignore_errors=True)
    if not root.exists():
        reasons = "".join(f"\n  {s}: {r}" for s, r in list(skipped.items())[:5])
        raise RunFailed(
            f"none of the {len(todo)} trajectories under --raw_dir={raw_dir} could be converted "
            f"(first reasons below); nothing was written{reasons}"
        )
    records = read_episode_records(root, missing_ok=True)
    frames = LeRobotDatasetMetadata(cfg.repo_id, root=root).total_frames if records else 0
    print(
        f"Converted {len(records)} trajectories ({frames} frames) to {root}; skipped {len(skipped)} broken "
        "ones" + "".join(f"\n  {s}: {r}" for s, r in skipped.items())
    )
    return {
        "episodes": len(records),
        "frames": frames,
        "skipped": len(skipped),
        "skipped_reasons": skipped,
        "cameras": [f"observation.images.image_{k}" for k in cameras],
    }


def _convert_to_video(cfg: ConvertBridgeConfig) -> dict:
    """``--video=true``: the image conversion (resumable) into a staging folder, then LeRobot's own
    image-to-video conversion into ``root``, with our episode records."""
    from lerobot.datasets.dataset_tools import convert_image_to_video_dataset

    check(cfg.root is not None, "root", None, "required: the folder the dataset is written to")
    root = Path(cfg.root)
    check(
        not (root / "meta" / "info.json").exists(),
        "root",
        root,
        "holds a dataset already (a finished video conversion); choose a new --root",
    )
    staging = root.parent / f".{root.name}.images"
    summary = convert(replace(cfg, root=staging, video=False, image_format="png"))
    logging.info(f"Encoding the cameras as videos into {root} (LeRobot's encoder) ...")
    convert_image_to_video_dataset(
        LeRobotDataset(cfg.repo_id, root=staging), output_dir=root, repo_id=cfg.repo_id
    )
    for name in (EPISODES_FILE, SKIPPED_FILE):
        shutil.copy(staging / name, root / name)
    shutil.rmtree(staging)
    print(f"Stored the cameras of {summary['episodes']} episodes as videos at {root}.")
    return summary


def _check(cfg: ConvertBridgeConfig) -> tuple[Path, Path, list[Path]]:
    """Every check on the config and the tree, before any work; the trajectories to consider."""
    check(cfg.raw_dir is not None, "raw_dir", None, "required: the raw BridgeData V2 tree")
    check(cfg.root is not None, "root", None, "required: the folder the dataset is written to")
    raw_dir, root = Path(cfg.raw_dir), Path(cfg.root)
    check(raw_dir.is_dir(), "raw_dir", raw_dir, "is not a folder")
    check_dataset_output(root, cfg.resume)
    check(cfg.num_processes >= 1, "num_processes", cfg.num_processes, "must be >= 1")
    check(cfg.num_workers is None or cfg.num_workers >= 1, "num_workers", cfg.num_workers, "must be >= 1")
    check(cfg.image_size >= 8, "image_size", cfg.image_size, "must be >= 8 pixels (e.g. 256, the raw size)")
    check(cfg.fps >= 1, "fps", cfg.fps, "must be >= 1 (Bridge: 5)")
    cfg.encode_params()  # a bad --image_format or --jpeg_quality fails here
    trajs = find_trajectories(raw_dir)
    if cfg.scenes:
        known = sorted({scene_of(t, raw_dir) for t in trajs})
        unknown = [s for s in cfg.scenes if s not in known]
        check(not unknown, "scenes", unknown, f"match no scene folder under {raw_dir}; scenes: {known}")
        trajs = [t for t in trajs if scene_of(t, raw_dir) in cfg.scenes]
    check(
        bool(trajs),
        "raw_dir",
        raw_dir,
        "holds no raw/traj_group*/traj* folders: is it a BridgeData V2 raw tree?",
    )
    if not cfg.resume and root.exists():  # empty (checked above): LeRobot creates the root itself
        root.rmdir()
    return raw_dir, root, trajs
