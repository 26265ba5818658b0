"""``lerobot-flap-convert-bridge``: raw BridgeData V2 trajectories to a LeRobotDataset v3.

Raw layout (REFERENCE: BridgeData V2): ``<raw_dir>/<scene>/<task...>/<dated collection>/raw/traj_group*/traj*/``
holding ``obs_dict.pkl`` (``full_state``: T x 7 xyz, roll-pitch-yaw, gripper), ``policy_out.pkl`` (T - 1
actions, as a list of dicts with ``actions`` or a list of arrays: delta xyz, delta rpy, gripper),
``images0..3/im_{t}.jpg`` and an optional ``lang.txt``.

Written: ``observation.images.image_k`` for the cameras found (camera 0, the fixed over-the-shoulder view,
is required), ``observation.state`` (7), ``action`` (7), ``action_padded`` (1, bool), fps 5, the task from
``lang.txt`` (first line; lines with "confidence" dropped) or the task folder's name.

The final frame: Bridge has one action fewer than images. The final frame is kept (it is the natural goal
image of the episode) with a zero action and ``action_padded = True``. A trajectory missing one of the
dataset's cameras gets black frames for it (recorded in ``missing_cameras``); broken trajectories (no
camera 0, missing images, unreadable pickles, inconsistent lengths) are skipped with a warning and counted.
``meta/flap_episodes.jsonl`` records each episode's scene, source folder and missing cameras, so the paper's
Target-Data ablation can select toy kitchen 2 (``select_episodes(root, scene="toykitchen2")``).

Speed: the worker threads decode, resize and re-encode every frame in memory (OpenCV releases the GIL)
and count its pixel values, one trajectory ahead of the main thread, which hands LeRobot the finished
episode (``LeRobotDataset.save_episode(episode_data=...)``: its own parquet writer, stats and metadata).
A JPEG is decoded at the smallest of libjpeg's 1/2, 1/4, 1/8 scales that still holds the stored size in
both directions (as PIL's ``draft``), so 128 px frames decode from 320 x 240. Frames are stored as JPEG
(``--image_format=jpeg``, quality ``--jpeg_quality``; Bridge's raw images are JPEGs) or lossless PNG
(``png``); both are ``dtype: image`` columns LeRobot decodes alike. Going through ``add_frame`` instead
would cost a PNG encode at zlib level 6 per frame (hard-coded in LeRobot 0.6.1), about 6x the decode.
The episode's image statistics come from those pixel counts (``image_stats``: exact, over every pixel);
LeRobot's own would re-decode every stored frame and run a float32 histogram over all its pixels, 3-4x
the time of the whole decode. Numeric features keep LeRobot's statistics.
"""

import json
import logging
import multiprocessing
import os
import pickle
import shutil
import time
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np
import PIL.Image
from lerobot.datasets import dataset_writer
from lerobot.datasets.compute_stats import DEFAULT_QUANTILES
from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from tqdm import tqdm

from ..errors import RunFailed, check, entrypoint
from ..utils import interrupts_deferred, sigterm_as_interrupt

EPISODES_FILE = "meta/flap_episodes.jsonl"
SKIPPED_FILE = "meta/flap_skipped.json"  # the trajectories a run skipped, with the reasons
MAX_CAMERAS = 4


@dataclass
class ConvertBridgeConfig:
    """Args:
    raw_dir: the raw BridgeData V2 tree. repo_id, root: the dataset to write (root must not exist unless resume).
    image_size: side of the stored (square-resized) images.
    scenes: keep only these scenes (the first folder under raw_dir), e.g. [toykitchen2]; empty keeps all.
    num_workers: threads decoding, resizing and encoding frames (OpenCV releases the GIL), per process;
        by default the machine's cores shared among the processes.
    num_processes: processes converting contiguous shares of the tree into datasets of their own, merged
        with LeRobot's ``aggregate_datasets`` at the end (LeRobot's writer runs in one thread per process);
        1 writes directly into ``root``.
    image_format: how frames are stored in the parquet files: jpeg (default) or png (lossless, larger, slower).
    jpeg_quality: JPEG quality (0-100) for image_format=jpeg.
    video: store the cameras as LeRobot video features (LeRobot's encoder and default codec, the hub's usual
        format): frames are first written losslessly (png) to ``.<root>.images`` beside ``root``, then
        encoded by LeRobot's ``convert_image_to_video_dataset`` into ``root``.
    resume: continue an interrupted conversion.
    """

    raw_dir: Path | None = None
    repo_id: str = "local/bridge"
    root: Path | None = None
    image_size: int = 256
    scenes: list[str] = field(default_factory=list)
    num_workers: int | None = None
    num_processes: int = 1
    image_format: str = "jpeg"
    jpeg_quality: int = 95
    fps: int = 5
    video: bool = False
    resume: bool = False

    def workers(self) -> int:
        return self.num_workers or max(1, (os.cpu_count() or 1) // self.num_processes)

    def encode_params(self) -> tuple[str, list[int]]:
        check(self.image_format in ("jpeg", "png"), "image_format", self.image_format, "use jpeg or png")
        if self.image_format == "jpeg":
            check(0 <= self.jpeg_quality <= 100, "jpeg_quality", self.jpeg_quality, "must be within 0..100")
            return ".jpg", [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality]
        return ".png", [cv2.IMWRITE_PNG_COMPRESSION, 1]


@dataclass
class Trajectory:
    path: Path
    scene: str
    task: str
    states: np.ndarray  # (T, 7)
    actions: np.ndarray  # (T, 7), the last row padded
    cameras: list[int]
    sizes: dict[int, tuple[int, int]]  # camera -> (width, height) of its first frame


class BrokenTrajectory(Exception):
    pass


def find_trajectories(raw_dir: Path) -> list[Path]:
    return sorted(p for p in raw_dir.glob("**/raw/traj_group*/traj*") if p.is_dir())


def scene_of(traj: Path, raw_dir: Path) -> str:
    return traj.relative_to(raw_dir).parts[0]


def task_of(traj: Path, raw_dir: Path) -> str:
    lang = traj / "lang.txt"
    if lang.exists():
        lines = [ln.strip() for ln in lang.read_text(errors="ignore").splitlines()]
        lines = [ln for ln in lines if ln and "confidence" not in ln.lower()]
        if lines:
            return lines[0]
    parts = traj.relative_to(raw_dir).parts
    raw_at = parts.index("raw")
    # <scene>/<task>/.../<date>/raw/...: the task folder is the one after the scene
    return parts[1].replace("_", " ") if raw_at >= 3 else parts[0].replace("_", " ")


def _load_pickle(path: Path):
    try:
        with open(path, "rb") as f:
            return pickle.load(f)
    except Exception as e:  # noqa: BLE001 - any unreadable pickle makes the trajectory broken
        raise BrokenTrajectory(f"{path.name} does not load ({type(e).__name__}: {e})") from e


def _actions(policy_out) -> np.ndarray:
    rows = [p["actions"] if isinstance(p, dict) else p for p in policy_out]
    return np.asarray(rows, dtype=np.float32).reshape(len(rows), -1)


def read_trajectory(traj: Path, raw_dir: Path) -> Trajectory:
    """Parse one trajectory's pickles and check its images exist (no decoding yet)."""
    for name in ("obs_dict.pkl", "policy_out.pkl"):
        if not (traj / name).exists():
            raise BrokenTrajectory(f"{name} is missing")
    obs = _load_pickle(traj / "obs_dict.pkl")
    states = np.asarray(obs["full_state"], dtype=np.float32)
    actions = _actions(_load_pickle(traj / "policy_out.pkl"))
    n = len(states)
    if states.ndim != 2 or states.shape[1] != 7 or actions.shape[1] != 7:
        raise BrokenTrajectory(f"unexpected shapes: state {states.shape}, actions {actions.shape}")
    if len(actions) != n - 1:
        raise BrokenTrajectory(f"{n} states but {len(actions)} actions (expected one fewer)")
    cameras = [k for k in range(MAX_CAMERAS) if (traj / f"images{k}").is_dir()]
    if 0 not in cameras:
        raise BrokenTrajectory("camera 0 (images0) is missing")
    sizes = {}
    for k in cameras:
        missing = [t for t in range(n) if not (traj / f"images{k}" / f"im_{t}.jpg").exists()]
        if missing:
            raise BrokenTrajectory(f"images{k} lacks {len(missing)} of {n} frames (e.g. im_{missing[0]}.jpg)")
        try:
            with PIL.Image.open(traj / f"images{k}" / "im_0.jpg") as im:  # reads the header only
                sizes[k] = im.size
        except (OSError, PIL.UnidentifiedImageError) as e:
            raise BrokenTrajectory(f"images{k}/im_0.jpg is not an image ({e})") from e
    padded = np.concatenate([actions, np.zeros((1, 7), np.float32)])
    return Trajectory(traj, scene_of(traj, raw_dir), task_of(traj, raw_dir), states, padded, cameras, sizes)


REDUCED_READS = {1: cv2.IMREAD_COLOR, 2: cv2.IMREAD_REDUCED_COLOR_2, 4: cv2.IMREAD_REDUCED_COLOR_4,
                 8: cv2.IMREAD_REDUCED_COLOR_8}


def jpeg_scale(width: int, height: int, size: int) -> int:
    """The largest libjpeg decoding reduction that keeps both sides of a ``width`` x ``height`` JPEG at
    least ``size``: decoding then stays a downsampling, at a fraction of the full decode's cost."""
    return max(f for f in REDUCED_READS if min(width, height) >= f * size or f == 1)


def decode(path: Path, size: int, scale: int = 1) -> np.ndarray:
    """One raw JPEG decoded at 1/``scale`` (``jpeg_scale``), resized to ``size`` x ``size``, in OpenCV's BGR
    order."""
    bgr = cv2.imread(str(path), REDUCED_READS[scale])
    if bgr is None:
        raise BrokenTrajectory(f"{path.name} does not decode")
    return cv2.resize(bgr, (size, size), interpolation=cv2.INTER_AREA)


def transcode(src: Path | None, size: int, scale: int, suffix: str, params: list[int]) -> tuple[dict, np.ndarray]:
    """Decode, resize and encode one frame (a black frame when ``src`` is None): the encoded image, as
    the Hugging Face ``Image`` feature takes it, and its pixel counts (``channel_histograms``)."""
    image = np.zeros((size, size, 3), np.uint8) if src is None else decode(src, size, scale)
    ok, buf = cv2.imencode(suffix, image, params)
    if not ok:
        raise BrokenTrajectory(f"{src} does not encode as {suffix}")
    return {"bytes": buf.tobytes(), "path": None}, channel_histograms(image)


def channel_histograms(bgr: np.ndarray) -> np.ndarray:
    """(3, 256) counts of each pixel value per channel of a uint8 BGR image, in RGB order (LeRobot's)."""
    return np.stack([cv2.calcHist([bgr], [c], None, [256], [0, 256])[:, 0] for c in (2, 1, 0)])


def image_stats(hist: np.ndarray, n_frames: int) -> dict[str, np.ndarray]:
    """LeRobot's per-episode statistics of an image feature (per channel, scaled to [0, 1], shape (3, 1, 1),
    with its dtypes; ``count`` is the number of frames) from the episode's summed ``channel_histograms``.
    Exact over every pixel of every frame, where LeRobot reads a sample of the frames (all of an episode
    under 100), bins values into a 5000-bin histogram for the quantiles and takes the std in float32."""
    values = np.arange(256, dtype=np.float64)
    total = hist.sum(axis=1)
    mean = hist @ values / total
    std = np.sqrt(np.maximum(hist @ values**2 / total - mean**2, 0.0))
    present = hist > 0
    stats = {"min": present.argmax(axis=1), "max": 255 - present[:, ::-1].argmax(axis=1), "mean": mean, "std": std}
    stats = {k: v.astype(np.float32) for k, v in stats.items()}
    cumulative = np.cumsum(hist, axis=1)
    for q in DEFAULT_QUANTILES:  # the first value whose cumulative count reaches q of the pixels, as LeRobot
        stats[f"q{int(q * 100):02d}"] = (cumulative < q * total[:, None]).sum(axis=1).astype(np.float64)
    stats = {k: (v / 255.0).reshape(3, 1, 1) for k, v in stats.items()}
    return {**stats, "count": np.array([n_frames])}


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


class EpisodeImages:
    """One trajectory's frames, queued on the pool to be transcoded, ready for LeRobot to write into its
    parquet files."""

    def __init__(self, pool: ThreadPoolExecutor, traj: Trajectory, cameras: list[int], cfg: ConvertBridgeConfig):
        suffix, params = cfg.encode_params()
        self.futures = {}
        for k in cameras:
            present = k in traj.cameras
            scale = jpeg_scale(*traj.sizes[k], cfg.image_size) if present else 1
            self.futures[f"observation.images.image_{k}"] = [
                pool.submit(transcode, traj.path / f"images{k}" / f"im_{t}.jpg" if present else None,
                            cfg.image_size, scale, suffix, params)
                for t in range(len(traj.states))
            ]

    def result(self) -> tuple[dict[str, list[dict]], dict[str, dict]]:
        """Wait for the frames; the encoded frames and their statistics per camera feature. A frame that
        fails to decode makes the trajectory broken."""
        images, stats = {}, {}
        for key, futures in self.futures.items():
            frames = [f.result() for f in futures]
            images[key] = [image for image, _ in frames]
            stats[key] = image_stats(sum(hist for _, hist in frames), len(frames))
        return images, stats

    def cancel(self) -> None:
        """Cancel the frames not started and wait for those that have."""
        futures = [f for fs in self.futures.values() for f in fs]
        for f in futures:
            f.cancel()
        for f in futures:
            if not f.cancelled():
                f.exception()


def _features(cameras: list[int], size: int) -> dict:
    feats = {
        f"observation.images.image_{k}": {"dtype": "image", "shape": (size, size, 3),
                                          "names": ["height", "width", "channels"]}
        for k in cameras
    }
    names = ["x", "y", "z", "roll", "pitch", "yaw", "gripper"]
    feats["observation.state"] = {"dtype": "float32", "shape": (7,), "names": names}
    feats["action"] = {"dtype": "float32", "shape": (7,), "names": [f"d{n}" for n in names[:6]] + ["gripper"]}
    feats["action_padded"] = {"dtype": "bool", "shape": (1,), "names": None}
    return feats


def _save(dataset: LeRobotDataset, traj: Trajectory, images: dict[str, list[dict]], stats: dict[str, dict]) -> None:
    """Hand LeRobot one finished episode: the buffer ``add_frame`` would have built (``index`` and
    ``task_index`` are filled in by ``save_episode``), with its frames' statistics."""
    n = len(traj.states)
    padded = np.zeros((n, 1), bool)
    padded[-1] = True
    with _image_stats_given(stats):
        dataset.save_episode(episode_data={
            "size": n, "task": [traj.task] * n, "episode_index": dataset.meta.total_episodes, "index": [],
            "task_index": [], "frame_index": np.arange(n), "timestamp": np.arange(n, dtype=np.float32) / dataset.meta.fps,
            "observation.state": list(traj.states), "action": list(traj.actions), "action_padded": list(padded),
            **images,
        })


def _records(root: Path) -> list[dict]:
    path = root / EPISODES_FILE
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.exists() else []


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
        check(size == cfg.image_size, "image_size", cfg.image_size,
              f"the dataset at {root} holds {size} px frames; pass --image_size={size} to resume it")
        records = _records(root)[: meta.total_episodes]
    done = {r["source"] for r in records}
    todo = [t for t in trajs if str(t.relative_to(raw_dir)) not in done]
    bar = tqdm(total=len(trajs), initial=len(trajs) - len(todo), desc="Converting", unit="traj", dynamic_ncols=True)
    try:
        if cfg.num_processes > 1 and len(todo) > 1:
            skipped = _convert_in_parts(cfg, raw_dir, root, todo, cameras, records, bar)
        else:
            def progress(episodes: int, skipped: int) -> None:
                bar.update(1)
                bar.set_postfix(episodes=len(records) + episodes, skipped=skipped)

            skipped = convert_part(cfg, raw_dir, root, todo, cameras, records, progress)
    finally:
        bar.close()
        if not cfg.resume and not _records(root):  # nothing converted: leave nothing that blocks the next attempt
            shutil.rmtree(root, ignore_errors=True)
    if not root.exists():
        reasons = "".join(f"\n  {s}: {r}" for s, r in list(skipped.items())[:5])
        raise RunFailed(f"none of the {len(todo)} trajectories under --raw_dir={raw_dir} could be converted "
                        f"(first reasons below); nothing was written{reasons}")
    records = _records(root)
    frames = LeRobotDatasetMetadata(cfg.repo_id, root=root).total_frames if records else 0
    print(f"Converted {len(records)} trajectories ({frames} frames) to {root}; skipped {len(skipped)} broken "
          "ones" + "".join(f"\n  {s}: {r}" for s, r in skipped.items()))
    return {"episodes": len(records), "frames": frames, "skipped": len(skipped), "skipped_reasons": skipped,
            "cameras": [f"observation.images.image_{k}" for k in cameras]}


def _convert_to_video(cfg: ConvertBridgeConfig) -> dict:
    """``--video=true``: the image conversion (resumable) into a staging folder, then LeRobot's own
    image-to-video conversion into ``root``, with our episode records."""
    from lerobot.datasets.dataset_tools import convert_image_to_video_dataset

    check(cfg.root is not None, "root", None, "required: the folder the dataset is written to")
    root = Path(cfg.root)
    check(not (root / "meta" / "info.json").exists(), "root", root,
          "holds a dataset already (a finished video conversion); choose a new --root")
    staging = root.parent / f".{root.name}.images"
    summary = convert(replace(cfg, root=staging, video=False, image_format="png"))
    logging.info(f"Encoding the cameras as videos into {root} (LeRobot's encoder) ...")
    convert_image_to_video_dataset(LeRobotDataset(cfg.repo_id, root=staging), output_dir=root, repo_id=cfg.repo_id)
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
    has_dataset = (root / "meta" / "info.json").exists()
    if cfg.resume:
        check(has_dataset, "resume", "true", f"there is no dataset at --root={root} to resume; drop --resume to start it")
    else:
        check(not has_dataset, "root", root, "holds a dataset; pass --resume=true to continue it, or choose a new --root")
        check(not root.exists() or not any(root.iterdir()), "root", root, "exists and is not empty; choose a new --root")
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
    check(bool(trajs), "raw_dir", raw_dir, "holds no raw/traj_group*/traj* folders: is it a BridgeData V2 raw tree?")
    if not cfg.resume and root.exists():  # empty (checked above): LeRobot creates the root itself
        root.rmdir()
    return raw_dir, root, trajs


def convert_part(cfg: ConvertBridgeConfig, raw_dir: Path, root: Path, todo: list[Path], cameras: list[int],
                 records: list[dict], progress) -> dict[str, str]:
    """Append ``todo`` to the dataset at ``root`` (created unless it exists), after ``records``, its
    episodes so far. ``progress(episodes, skipped)`` is called after each trajectory. Interrupted, it keeps
    what is written. Returns the skipped trajectories with their reasons."""
    if (root / "meta" / "info.json").exists():
        dataset = LeRobotDataset.resume(cfg.repo_id, root=root)
    else:
        dataset = LeRobotDataset.create(cfg.repo_id, fps=cfg.fps, features=_features(cameras, cfg.image_size),
                                        root=root, use_videos=False)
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
            yield traj, EpisodeImages(pool, traj, cameras, cfg)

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
                    _save(dataset, traj, frames, stats)
                    records.append({"episode_index": len(records), "scene": traj.scene,
                                    "source": str(traj.path.relative_to(raw_dir)), "task": traj.task,
                                    "missing_cameras": [k for k in cameras if k not in traj.cameras]})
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
            _write_records(root, records)
            (root / SKIPPED_FILE).write_text(json.dumps(skipped))
    return skipped


def _write_records(root: Path, records: list[dict]) -> None:
    (root / "meta").mkdir(parents=True, exist_ok=True)
    with open(root / EPISODES_FILE, "w") as f:
        for r in records:
            f.write(json.dumps(r) + "\n")


def _part_worker(cfg, raw_dir, part_root, todo, cameras, handled, skipped) -> None:
    """One process of ``--num_processes``: converts its share into a dataset of its own, counting the
    trajectories it handled and skipped in the shared ``handled`` and ``skipped`` for the parent's bar."""
    import datasets

    datasets.disable_progress_bars()
    logging.basicConfig(level=logging.WARNING)

    def progress(n_episodes: int, n_skipped: int) -> None:
        handled.value, skipped.value = n_episodes + n_skipped, n_skipped

    with sigterm_as_interrupt():
        try:
            convert_part(cfg, raw_dir, part_root, todo, cameras, [], progress)
        except KeyboardInterrupt:  # a second interrupt after the part was finalized
            pass


def _convert_in_parts(cfg, raw_dir: Path, root: Path, todo: list[Path], cameras: list[int],
                      records: list[dict], bar) -> dict[str, str]:
    """``--num_processes`` processes convert contiguous shares of ``todo`` into datasets of their own,
    merged into ``root`` (after its existing episodes, in the raw tree's order) by LeRobot's
    ``aggregate_datasets``; interrupted, the finished episodes of every share are merged."""
    parts_dir = root.parent / f".{root.name}.parts"
    shutil.rmtree(parts_dir, ignore_errors=True)  # a share left by a killed run: its episodes are redone
    shares = [list(s) for s in np.array_split(np.array(todo, dtype=object), min(cfg.num_processes, len(todo)))]
    ctx = multiprocessing.get_context("spawn")
    handled = [ctx.Value("i", 0) for _ in shares]
    skipped_counts = [ctx.Value("i", 0) for _ in shares]
    procs = [ctx.Process(target=_part_worker, args=(cfg, raw_dir, parts_dir / f"part-{i}", share, cameras, h, s))
             for i, (share, h, s) in enumerate(zip(shares, handled, skipped_counts, strict=True))]
    for p in procs:
        p.start()
    interrupted = None
    try:
        while any(p.is_alive() for p in procs):
            time.sleep(0.2)
            bar.n = bar.initial + sum(h.value for h in handled)
            bar.set_postfix(processes=sum(p.is_alive() for p in procs), skipped=sum(s.value for s in skipped_counts))
    except KeyboardInterrupt as interrupt:
        logging.warning("Interrupted: merging the episodes converted so far.")
        interrupted = interrupt
        for p in procs:
            p.terminate()  # SIGTERM: each finalizes its share
    finally:
        with interrupts_deferred(reraise=False):
            for p in procs:
                p.join()
            skipped = _merge_parts(cfg, root, [parts_dir / f"part-{i}" for i in range(len(shares))], records)
            shutil.rmtree(parts_dir, ignore_errors=True)
    if interrupted:
        raise interrupted
    failed = [p.exitcode for p in procs if p.exitcode != 0]
    if failed:
        raise RunFailed(f"{len(failed)} conversion process(es) failed (exit codes {failed}, their errors are "
                        "above); the episodes converted so far are merged, --resume=true continues.")
    return skipped


def _merge_parts(cfg, root: Path, parts: list[Path], records: list[dict]) -> dict[str, str]:
    """Aggregate ``root`` (if it holds episodes) and the shares into ``root``, with their records."""
    from lerobot.datasets.aggregate import aggregate_datasets

    skipped: dict[str, str] = {}
    done_parts, merged = [], list(records)
    for part in parts:
        if (part / SKIPPED_FILE).exists():
            skipped.update(json.loads((part / SKIPPED_FILE).read_text()))
        part_records = _records(part)
        if part_records and (part / "meta" / "info.json").exists():
            done_parts.append(part)
            merged += [{**r, "episode_index": len(merged) + i} for i, r in enumerate(part_records)]
    if done_parts:
        sources = ([root] if records else []) + done_parts
        fresh = root.with_name(f".{root.name}.merging")
        shutil.rmtree(fresh, ignore_errors=True)
        aggregate_datasets([cfg.repo_id] * len(sources), cfg.repo_id, roots=sources, aggr_root=fresh)
        _write_records(fresh, merged)
        if root.exists():
            old = root.with_name(f".{root.name}.old")
            root.rename(old)
            fresh.rename(root)
            shutil.rmtree(old)
        else:
            fresh.rename(root)
    return skipped


@entrypoint(resume_hint="the converted episodes are kept; continue with the same command and --resume=true.")
def main(cfg: ConvertBridgeConfig):
    import datasets

    logging.basicConfig(level=logging.INFO)
    datasets.disable_progress_bars()  # one "Map" bar per episode from LeRobot's image embedding; ours suffices
    convert(cfg)


if __name__ == "__main__":
    main()
