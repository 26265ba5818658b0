"""What ``lerobot-train``'s DataLoader iterates when it trains FLAP.

LeRobot decodes every image of every sampled frame. FLAP needs images only while its backbone trains;
afterwards it reads its cached features by frame index, and decoding would cap the step rate (about 25
batches/s of 128 frames with two workers on a 2-core machine, against more than 100 steps/s of the
cached update). ``FLAPTrainingFrames`` wraps the LeRobotDataset: it returns LeRobot's frames until the
policy calls :func:`images_no_longer_needed`, then only the cheap columns (index, episode and frame
index, timestamp, action and the non-image observations such as the state, which LeRobot's processors
expect), read once from the arrow table. The switch is a flag in shared memory, so
the loader's worker processes see it; it is checked once per batch so no batch mixes the two forms.

LeRobot has no dataset hook, so :func:`install_dataset_hook` wraps ``lerobot.datasets.factory.make_dataset``
(called through the module at run time by ``make_train_eval_datasets``) for ``--policy.type=flap`` runs.
With ``--dataset.eval_split > 0`` LeRobot builds the train split directly; FLAP then trains as well,
only with LeRobot's full decoding.
"""

from __future__ import annotations

import functools
import logging
import multiprocessing as mp
import weakref
from pathlib import Path

import numpy as np
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from ..errors import check_dataset_root

_live: weakref.WeakSet = weakref.WeakSet()
_runs: dict[str, LeRobotDataset] = {}  # dataset root -> the dataset lerobot-train iterates


def training_dataset(root) -> LeRobotDataset | None:
    """The LeRobotDataset ``lerobot-train`` built for the dataset at ``root`` (its ``--dataset.episodes`` and
    ``--dataset.video_backend``), or None outside such a run."""
    return _runs.get(str(Path(root).resolve()))


class FLAPTrainingFrames(torch.utils.data.Dataset):
    """A LeRobotDataset that stops decoding images once FLAP's feature cache exists (see module doc)."""

    def __init__(self, dataset: LeRobotDataset):
        self.dataset = dataset
        self._images_needed = mp.Value("b", 1, lock=False)
        self._columns: dict[str, torch.Tensor] | None = None
        visual = set(dataset.meta.camera_keys)
        self._cheap_keys = [k for k in dataset.hf_dataset.column_names if k not in visual]
        # LeRobot's processors need some observation in a batch; without a non-image one keep decoding.
        if any(k.startswith("observation.") for k in self._cheap_keys):
            _live.add(self)

    def __len__(self) -> int:
        return len(self.dataset)

    def __getattr__(self, name):  # meta, episodes, num_frames, absolute_to_relative_idx, ...
        if name == "dataset":
            raise AttributeError(name)
        return getattr(self.dataset, name)

    @property
    def images_needed(self) -> bool:
        return bool(self._images_needed.value)

    def _cheap_item(self, idx: int) -> dict:
        if self._columns is None:
            table = self.dataset.hf_dataset.select_columns(self._cheap_keys).with_format("numpy")[:]
            self._columns = {k: torch.from_numpy(np.asarray(v)) for k, v in table.items()}
        return {k: v[idx] for k, v in self._columns.items()}

    def __getitem__(self, idx: int) -> dict:
        return self.dataset[idx] if self.images_needed else self._cheap_item(idx)

    def __getitems__(self, indices: list[int]) -> list[dict]:
        fetch = self.dataset.__getitem__ if self.images_needed else self._cheap_item
        return [fetch(i) for i in indices]


def _restrict_nonfinite_stats(dataset: LeRobotDataset) -> None:
    """LeRobot normalizes with statistics over every episode, so one excluded episode with NaN actions would
    still poison every batch: where a feature's statistics are not finite, use those of the selected episodes
    (LeRobot's per-episode statistics, aggregated by LeRobot)."""
    from lerobot.datasets.compute_stats import aggregate_stats

    bad = [key for key, stats in dataset.meta.stats.items()
           if any(not np.isfinite(np.asarray(v, dtype=np.float64)).all() for v in stats.values())]
    if not bad:
        return
    import pyarrow.parquet as pq

    # LeRobot keeps each episode's statistics in its episodes metadata files (not loaded by LeRobotDataset)
    table = pq.read_table(Path(dataset.root) / "meta" / "episodes").to_pandas().set_index("episode_index")
    rows = [table.loc[e] for e in sorted(dataset.episodes)]
    per_episode = [{key: {stat: np.stack(np.asarray(row[f"stats/{key}/{stat}"])).astype(np.float64)
                          for stat in dataset.meta.stats[key]} for key in bad} for row in rows]
    for key, stats in aggregate_stats(per_episode).items():
        dataset.meta.stats[key] = stats
    logging.warning(f"FLAP: the dataset's statistics of {bad} are not finite; normalizing with those of the "
                    f"{len(rows)} selected episodes instead.")


def images_no_longer_needed() -> None:
    """Tell every live FLAPTrainingFrames (and its loader workers) to stop decoding images."""
    for frames in list(_live):
        frames._images_needed.value = 0


def install_dataset_hook() -> None:
    """Make ``lerobot-train --policy.type=flap`` iterate :class:`FLAPTrainingFrames` (idempotent)."""
    import lerobot.datasets.factory as factory

    if getattr(factory.make_dataset, "_flap_hook", False):
        return
    original = factory.make_dataset

    @functools.wraps(original)
    def make_dataset(cfg):
        policy = getattr(cfg, "policy", None)
        flap = policy is not None and policy.type == "flap"
        if flap:
            check_dataset_root(cfg.dataset.root)  # one line, instead of LeRobot falling back to the hub
            if cfg.dataset.image_transforms.enable:
                logging.warning("FLAP: --dataset.image_transforms apply to the backbone stage only; the latent "
                                "stage reads the cached codes of the frames as stored, unaugmented.")
        dataset = original(cfg)
        if flap and isinstance(dataset, LeRobotDataset):
            _runs[str(Path(dataset.root).resolve())] = dataset  # its episodes and video backend, for the cache
            if dataset.episodes is not None:  # the feature cache and the data checks cover only these
                _restrict_nonfinite_stats(dataset)
            return FLAPTrainingFrames(dataset)
        return dataset

    make_dataset._flap_hook = True
    factory.make_dataset = make_dataset
