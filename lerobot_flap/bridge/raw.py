"""The raw BridgeData V2 format (REFERENCE: BridgeData V2), read without decoding any image.

Layout: ``<raw_dir>/<scene>/<task...>/<dated collection>/raw/traj_group*/traj*/`` holding ``obs_dict.pkl``
(``full_state``: T x 7 xyz, roll-pitch-yaw, gripper), ``policy_out.pkl`` (T - 1 actions, as a list of dicts
with ``actions`` or a list of arrays: delta xyz, delta rpy, gripper), ``images0..3/im_{t}.jpg`` and an
optional ``lang.txt``. Camera 0, the fixed over-the-shoulder view, is required.

Bridge has one action fewer than images. The final frame is kept (it is the natural goal image of the
episode) with a zero action, flagged by ``action_padded = True`` when written.
"""

import pickle
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import PIL.Image

MAX_CAMERAS = 4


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
