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
"""

import json
import logging
import pickle
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from lerobot.configs import parser
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from tqdm import tqdm

from ..utils import sigterm_as_interrupt

EPISODES_FILE = "meta/flap_episodes.jsonl"
MAX_CAMERAS = 4


@dataclass
class ConvertBridgeConfig:
    """Args:
    raw_dir: the raw BridgeData V2 tree. repo_id, root: the dataset to write (root must not exist unless resume).
    image_size: side of the stored (square-resized) images.
    scenes: keep only these scenes (the first folder under raw_dir), e.g. [toykitchen2]; empty keeps all.
    num_workers: threads decoding JPEGs (OpenCV releases the GIL) and threads of LeRobot's PNG writer.
    resume: continue an interrupted conversion.
    """

    raw_dir: Path | None = None
    repo_id: str = "local/bridge"
    root: Path | None = None
    image_size: int = 256
    scenes: list[str] = field(default_factory=list)
    num_workers: int = 2
    fps: int = 5
    resume: bool = False


@dataclass
class Trajectory:
    path: Path
    scene: str
    task: str
    states: np.ndarray  # (T, 7)
    actions: np.ndarray  # (T, 7), the last row padded
    cameras: list[int]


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
    for k in cameras:
        missing = [t for t in range(n) if not (traj / f"images{k}" / f"im_{t}.jpg").exists()]
        if missing:
            raise BrokenTrajectory(f"images{k} lacks {len(missing)} of {n} frames (e.g. im_{missing[0]}.jpg)")
    padded = np.concatenate([actions, np.zeros((1, 7), np.float32)])
    return Trajectory(traj, scene_of(traj, raw_dir), task_of(traj, raw_dir), states, padded, cameras)


def decode(path: Path, size: int) -> np.ndarray:
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise BrokenTrajectory(f"{path.name} does not decode")
    return cv2.cvtColor(cv2.resize(bgr, (size, size), interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2RGB)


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


def _records(root: Path) -> list[dict]:
    path = root / EPISODES_FILE
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.exists() else []


def convert(cfg: ConvertBridgeConfig) -> dict:
    if cfg.raw_dir is None or cfg.root is None:
        raise ValueError("--raw_dir and --root are required.")
    raw_dir, root = Path(cfg.raw_dir), Path(cfg.root)
    if not raw_dir.is_dir():
        raise ValueError(f"--raw_dir={raw_dir} is not a folder.")
    if cfg.resume and not (root / "meta" / "info.json").exists():
        raise ValueError(f"--resume=true but there is no dataset at {root} to resume.")
    if not cfg.resume and root.exists():
        raise ValueError(f"{root} exists; pass --resume=true to continue it, or choose a new --root.")
    trajs = find_trajectories(raw_dir)
    if cfg.scenes:
        known = sorted({scene_of(t, raw_dir) for t in trajs})
        unknown = [s for s in cfg.scenes if s not in known]
        if unknown:
            raise ValueError(f"--scenes {unknown} match no scene folder under {raw_dir}; scenes: {known}.")
        trajs = [t for t in trajs if scene_of(t, raw_dir) in cfg.scenes]
    if not trajs:
        raise ValueError(f"no raw/traj_group*/traj* folders under {raw_dir}.")

    cameras = sorted({k for t in trajs for k in range(MAX_CAMERAS) if (t / f"images{k}").is_dir()})
    if cfg.resume:
        dataset = LeRobotDataset.resume(cfg.repo_id, root=root, image_writer_threads=cfg.num_workers)
        cameras = sorted(int(k.rsplit("_", 1)[1]) for k in dataset.meta.camera_keys)
    else:
        dataset = LeRobotDataset.create(cfg.repo_id, fps=cfg.fps, features=_features(cameras, cfg.image_size),
                                        root=root, use_videos=False, image_writer_threads=cfg.num_workers)
    records = _records(root)[: dataset.meta.total_episodes]
    done = {r["source"] for r in records}
    skipped: dict[str, str] = {}
    pool = ThreadPoolExecutor(max_workers=max(1, cfg.num_workers))
    bar = tqdm(trajs, desc="Converting", unit="traj", dynamic_ncols=True)
    try:
        for traj_path in bar:
            source = str(traj_path.relative_to(raw_dir))
            if source in done:
                continue
            try:
                traj = read_trajectory(traj_path, raw_dir)
                frames = {k: list(pool.map(decode, [traj_path / f"images{k}" / f"im_{t}.jpg"
                                                    for t in range(len(traj.states))],
                                           [cfg.image_size] * len(traj.states)))
                          for k in traj.cameras if k in cameras}
            except BrokenTrajectory as e:
                skipped[source] = str(e)
                logging.warning(f"skipping {source}: {e}")
                continue
            black = np.zeros((cfg.image_size, cfg.image_size, 3), np.uint8)
            for t in range(len(traj.states)):
                frame = {f"observation.images.image_{k}": frames[k][t] if k in frames else black for k in cameras}
                frame.update({"observation.state": traj.states[t], "action": traj.actions[t],
                              "action_padded": np.array([t == len(traj.states) - 1]), "task": traj.task})
                dataset.add_frame(frame)
            dataset.save_episode()
            records.append({"episode_index": len(records), "scene": traj.scene, "source": source, "task": traj.task,
                            "missing_cameras": [k for k in cameras if k not in frames]})
            bar.set_postfix(episodes=len(records), skipped=len(skipped))
    except KeyboardInterrupt:
        logging.warning(f"Interrupted: keeping the {len(records)} converted episodes; --resume=true continues.")
        dataset.clear_episode_buffer()
    finally:
        bar.close()
        pool.shutdown()
        dataset.finalize()
        (root / "meta").mkdir(parents=True, exist_ok=True)
        with open(root / EPISODES_FILE, "w") as f:
            for r in records:
                f.write(json.dumps(r) + "\n")
    summary = {"episodes": len(records), "frames": dataset.meta.total_frames, "skipped": len(skipped),
               "skipped_reasons": skipped, "cameras": [f"observation.images.image_{k}" for k in cameras]}
    print(f"Converted {len(records)} trajectories ({dataset.meta.total_frames} frames) to {root}; "
          f"skipped {len(skipped)} broken ones" + "".join(f"\n  {s}: {r}" for s, r in skipped.items()))
    return summary


@parser.wrap()
def main(cfg: ConvertBridgeConfig):
    logging.basicConfig(level=logging.INFO)
    with sigterm_as_interrupt():
        convert(cfg)


if __name__ == "__main__":
    main()
