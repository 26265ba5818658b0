"""A tiny, learnable, image-based LeRobotDataset: a dot that an agent steers across a 2-D arena.

Used by the tests, the benchmarks and ``make demo`` so that nothing needs to be downloaded. The image
shows the dot (red) on a textured background; the action is the dot's 2-D velocity, so reaching a goal
image is a real (if easy) goal-conditioned control problem: the offline RL losses go down on it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset


def _render(pos: np.ndarray, size: int, background: np.ndarray) -> np.ndarray:
    """Render the dot at ``pos`` in [-1, 1]^2 onto ``background`` (H, W, 3) uint8."""
    img = background.copy()
    c = ((pos + 1.0) / 2.0 * (size - 1)).round().astype(int)
    r = max(1, size // 8)
    y0, y1 = max(0, c[1] - r), min(size, c[1] + r + 1)
    x0, x1 = max(0, c[0] - r), min(size, c[0] + r + 1)
    img[y0:y1, x0:x1] = (230, 30, 30)
    return img


def make_toy_dataset(
    root: str | Path,
    *,
    repo_id: str = "local/flap_toy",
    episode_lengths: list[int] | tuple[int, ...] = (40, 32, 25, 12),
    image_size: int = 48,
    n_cameras: int = 1,
    state_dim: int = 2,
    fps: int = 10,
    seed: int = 0,
    action_nan_episode: int | None = None,
    common_start: bool = False,
    video: bool = False,
) -> LeRobotDataset:
    """Write a toy dataset at ``root`` (which must not exist) and return it.

    Each episode moves the dot from a random start towards a random waypoint with noisy velocity
    actions in [-1, 1]^2. Cameras are ``observation.images.image_0..n-1`` (camera k sees the arena
    with its own background tint). ``action_nan_episode`` plants a NaN action (for bad-input tests).
    ``common_start``: every episode starts at the centre on the same background, so only the goal (a later
    frame) tells where the dot is heading: the dataset on which goal use can be measured. ``video``: the
    cameras are stored as LeRobot video features (its encoder and default codec), as most hub datasets are.
    """
    rng = np.random.default_rng(seed)
    features = {
        f"observation.images.image_{k}": {
            "dtype": "video" if video else "image",
            "shape": (image_size, image_size, 3),
            "names": ["height", "width", "channels"],
        }
        for k in range(n_cameras)
    }
    features["observation.state"] = {"dtype": "float32", "shape": (state_dim,), "names": None}
    features["action"] = {"dtype": "float32", "shape": (2,), "names": None}
    ds = LeRobotDataset.create(repo_id, fps=fps, features=features, root=root, use_videos=video)
    yy, xx = np.mgrid[0:image_size, 0:image_size]
    for ep, length in enumerate(episode_lengths):
        if common_start:
            rng_bg = np.random.default_rng(seed)
        backgrounds = []
        for k in range(n_cameras):
            tint = (rng_bg if common_start else rng).integers(40, 120, size=3)
            bg = np.stack([tint[i] + 20 * np.sin((xx + yy * (k + 1)) / 5.0 + i) for i in range(3)], -1)
            backgrounds.append(bg.clip(0, 255).astype(np.uint8))
        pos = np.zeros(2) if common_start else rng.uniform(-0.8, 0.8, size=2)
        target = rng.uniform(-0.8, 0.8, size=2)
        for t in range(length):
            direction = target - pos
            action = np.clip(direction * 3.0 + rng.normal(0, 0.3, size=2), -1, 1).astype(np.float32)
            if action_nan_episode == ep and t == length // 2:
                action[0] = np.nan
            frame = {f"observation.images.image_{k}": _render(pos, image_size, backgrounds[k]) for k in range(n_cameras)}
            state = np.zeros(state_dim, dtype=np.float32)
            state[:2] = pos
            frame.update({"observation.state": state, "action": action, "task": "move the dot"})
            ds.add_frame(frame)
            pos = np.clip(pos + 0.08 * np.nan_to_num(action), -1, 1)
        ds.save_episode()
    ds.finalize()
    return ds
