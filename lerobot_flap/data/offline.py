"""The offline dataset as FLAP's latent stage sees it: the frames' arrow table, their episode ends, and the
checks that must pass before any training work starts."""

from __future__ import annotations

import logging
from functools import cached_property
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata

from ..errors import UsageError
from .loader import training_dataset
from .relabel import episode_end_per_frame


class OfflineFrames:
    """Lazy access to a LeRobotDataset's frames from the metadata LeRobot hands the policy: every episode, or
    only ``episodes`` (by default those the run's ``--dataset.episodes`` selected)."""

    def __init__(self, meta: LeRobotDatasetMetadata, episodes: list[int] | None = None):
        self.meta = meta
        run = training_dataset(meta.root)
        if episodes is None and run is not None:
            episodes = run.episodes
        self.episodes = None if episodes is None else sorted(episodes)
        self.video_backend = None if run is None else run._video_backend  # None: LeRobot's default

    @cached_property
    def table(self) -> pa.Table:
        """The selected frames' arrow table (memory-mapped parquet; images stay encoded)."""
        table = LeRobotDataset(self.meta.repo_id, root=self.meta.root).hf_dataset.data.table
        if self.episodes is None:
            return table
        return table.filter(pc.is_in(table.column("episode_index"), pa.array(self.episodes, table["episode_index"].type)))

    @cached_property
    def episode_end(self) -> torch.Tensor:
        """Per absolute frame index, the exclusive end of its episode; -1 for frames not selected."""
        eps = self.meta.episodes
        end = episode_end_per_frame(
            np.asarray(eps["dataset_from_index"]), np.asarray(eps["dataset_to_index"]), self.meta.total_frames
        )
        if self.episodes is not None:
            keep = torch.zeros(len(end), dtype=torch.bool)
            keep[torch.from_numpy(self.table.column("index").to_numpy().astype(np.int64))] = True
            end = torch.where(keep, end, torch.full_like(end, -1))
        return end

    def episode_lengths(self) -> dict[int, int]:
        eps = self.meta.episodes
        chosen = None if self.episodes is None else set(self.episodes)
        return {
            int(e): int(b - a)
            for e, a, b in zip(eps["episode_index"], eps["dataset_from_index"], eps["dataset_to_index"], strict=True)
            if chosen is None or int(e) in chosen
        }

    def check(self, *, dt: int) -> None:
        """Reject non-finite actions (naming the episodes) and warn about episodes too short for ``dt``."""
        actions = self.table.column("action").combine_chunks()
        values = actions.flatten() if pa.types.is_list(actions.type) or pa.types.is_fixed_size_list(actions.type) else actions
        finite = np.isfinite(np.asarray(values.to_numpy(zero_copy_only=False), dtype=np.float64))
        if not finite.all():
            per_row = finite.reshape(len(actions), -1).all(axis=1)
            bad_eps = np.unique(self.table.column("episode_index").to_numpy()[~per_row])
            raise UsageError(
                f"--dataset.repo_id={self.meta.repo_id}: NaN or infinite actions in episode(s) "
                f"{bad_eps.tolist()} ({int((~per_row).sum())} frames); remove or repair those episodes "
                "(e.g. --dataset.episodes='[...]' without them) before training FLAP"
            )
        short = sorted(e for e, n in self.episode_lengths().items() if n <= dt)
        if short:
            logging.warning(
                f"FLAP: {len(short)} episode(s) have at most affordance.dt={dt} frames and give no affordance "
                f"pair (they are still used for RL): {short[:20]}{' ...' if len(short) > 20 else ''}"
            )

    def has_images(self, key: str) -> bool:
        return key in self.table.column_names and pa.types.is_struct(self.table.column(key).type)

    def is_video(self, key: str) -> bool:
        return self.meta.features.get(key, {}).get("dtype") == "video"

    def video_episodes(self, key: str):
        """Each selected episode's frames of the video feature ``key``, decoded once, in order, through
        LeRobot's decoder (the run's video backend): ``(absolute indices (T,), uint8 (T, 3, H, W))``."""
        from lerobot.datasets.video_utils import decode_video_frames

        index = self.table.column("index").to_numpy().astype(np.int64)
        episode = self.table.column("episode_index").to_numpy()
        timestamp = self.table.column("timestamp").to_numpy().astype(np.float64)
        starts = np.flatnonzero(np.r_[True, episode[1:] != episode[:-1]])
        for start, stop in zip(starts, np.r_[starts[1:], len(episode)], strict=True):
            ep = int(episode[start])
            offset = self.meta.episodes[ep][f"videos/{key}/from_timestamp"]
            path = Path(self.meta.root) / self.meta.get_video_file_path(ep, key)
            frames = decode_video_frames(path, (timestamp[start:stop] + offset).tolist(), tolerance_s=1e-4,
                                         backend=self.video_backend, return_uint8=True)
            yield torch.from_numpy(index[start:stop]), frames

