"""Synthetic raw BridgeData V2 trees in the exact raw layout (tests and benchmarks build them; nothing is
downloaded)."""

import pickle
from pathlib import Path

import cv2
import numpy as np


def write_traj(
    traj: Path,
    *,
    length: int,
    cameras=(0, 1),
    policy_out="dicts",
    lang: str | None = None,
    drop_image: tuple[int, int] | None = None,
    corrupt_pickle: bool = False,
    seed: int = 0,
    textured: bool = False,
    image_hw: tuple[int, int] = (48, 64),
) -> None:
    """One trajectory; its frames are flat colours coding camera and step, or blurred noise if textured."""
    rng = np.random.default_rng(seed)
    traj.mkdir(parents=True)
    state = np.cumsum(rng.normal(0, 0.01, (length, 7)), 0).astype(np.float32)
    state[:, 0] = np.arange(length)  # state x encodes the time step: alignment checks read it back
    with open(traj / "obs_dict.pkl", "wb") as f:
        pickle.dump({"full_state": state, "time_stamp": np.arange(length) / 5.0}, f)
    actions = rng.uniform(-1, 1, (length - 1, 7)).astype(np.float32)
    actions[:, 0] = np.arange(length - 1) + 0.5  # action x encodes its step too
    out = [{"actions": a} for a in actions] if policy_out == "dicts" else [a for a in actions]
    with open(traj / "policy_out.pkl", "wb") as f:
        if corrupt_pickle:
            f.write(b"\x80\x04not a pickle")
        else:
            pickle.dump(out, f)
    for k in cameras:
        (traj / f"images{k}").mkdir()
        for t in range(length):
            if drop_image == (k, t):
                continue
            if textured:
                img = cv2.GaussianBlur(rng.integers(0, 256, (*image_hw, 3), dtype=np.uint8), (0, 0), 2)
            else:
                img = np.full((*image_hw, 3), 40 * k + 3 * t, np.uint8)
            cv2.imwrite(str(traj / f"images{k}" / f"im_{t}.jpg"), img)
    if lang is not None:
        (traj / "lang.txt").write_text(lang)


def make_raw_bridge(raw: Path) -> dict:
    """Two scenes, each quirk once. Returns what a correct conversion must produce."""
    tk2 = raw / "toykitchen2" / "put_pot_in_sink" / "2022-01-01_10-00-00" / "raw" / "traj_group0"
    tk1 = raw / "toykitchen1" / "open_microwave" / "00" / "2022-02-02_11-00-00" / "raw" / "traj_group0"
    write_traj(tk2 / "traj0", length=6, lang="put the pot in the sink\nconfidence: 1.0\n", seed=0)
    write_traj(tk2 / "traj1", length=5, policy_out="arrays", lang="confidence: 0.9\nmove the pot\n", seed=1)
    write_traj(tk2 / "traj2", length=4, cameras=(0,), seed=2)  # missing camera 1, no lang.txt
    write_traj(tk1 / "traj0", length=7, cameras=(0, 1), seed=3)
    write_traj(tk1 / "traj1", length=5, drop_image=(1, 3), seed=4)  # broken: a missing image
    write_traj(tk1 / "traj2", length=5, corrupt_pickle=True, seed=5)  # broken: an unreadable pickle
    return {
        "episodes": 4,
        "frames": 6 + 5 + 4 + 7,
        "skipped": 2,
        "tasks": ["open microwave", "put the pot in the sink", "move the pot", "put pot in sink"],
    }
