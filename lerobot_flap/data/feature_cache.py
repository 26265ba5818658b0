"""The frozen backbone's features of every dataset frame, computed once.

Once the VQ-VAE is frozen, FLAP's encoder, IQL and affordance stage never needs the images again: the
state, next state and relabeled goal of a sample become table lookups by absolute frame index. The cache
stores codebook indices (``(H/4)^2`` small integers per frame), from which the quantized features are an
embedding lookup. It is keyed by a fingerprint of the backbone's weights, so a changed backbone (a new
stage, a loaded checkpoint) means a rebuild.
"""

from __future__ import annotations

import hashlib
import logging
from concurrent.futures import ThreadPoolExecutor
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import pyarrow as pa
import torch
from torch import Tensor
from tqdm import tqdm

from .images import decode_png_bytes, resize_images


def backbone_fingerprint(backbone: torch.nn.Module) -> str:
    """A short hash of the backbone's weights."""
    h = hashlib.sha1()
    for name, tensor in sorted(backbone.state_dict().items()):
        h.update(name.encode())
        h.update(tensor.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()[:16]


@dataclass
class FeatureCache:
    """``codes[i]``: ``(h, w)`` int16 codebook indices of absolute frame ``i``; ``episode_end[i]``: the
    exclusive end index of frame ``i``'s episode; ``fingerprint``: the backbone it came from."""

    codes: Tensor
    episode_end: Tensor
    fingerprint: str

    @property
    def num_frames(self) -> int:
        return self.codes.shape[0]


def _image_chunks(column: pa.ChunkedArray, index: Tensor, batch_size: int) -> Iterator[tuple[Tensor, Tensor]]:
    with ThreadPoolExecutor(max_workers=2) as pool:
        for start in range(0, len(index), batch_size):
            chunk = column.slice(start, batch_size).to_pylist()
            images = np.stack(list(pool.map(lambda c: decode_png_bytes(c["bytes"]), chunk)))
            yield index[start:start + len(chunk)], torch.from_numpy(images).permute(0, 3, 1, 2)


def _video_chunks(episodes: Iterator[tuple[Tensor, Tensor]], batch_size: int) -> Iterator[tuple[Tensor, Tensor]]:
    """Batches of at most ``batch_size`` frames; the next episode is decoded on a thread meanwhile."""
    with ThreadPoolExecutor(max_workers=1) as pool:
        pending = pool.submit(next, episodes, None)
        while (episode := pending.result()) is not None:
            pending = pool.submit(next, episodes, None)
            frames_index, frames = episode
            for start in range(0, len(frames_index), batch_size):
                yield frames_index[start:start + batch_size], frames[start:start + batch_size]


def _image_column(table: pa.Table, key: str) -> pa.ChunkedArray:
    column = table.column(key)
    if not pa.types.is_struct(column.type):
        raise ValueError(
            f"feature {key!r} is not stored as images in the dataset's parquet files (type {column.type}); "
            "FLAP's feature cache needs a dataset recorded with dtype 'image' (use_videos=False)."
        )
    return column


@torch.no_grad()
def build_feature_cache(
    backbone,
    hf_table: pa.Table,
    episode_end: Tensor,
    *,
    image_key: str,
    image_size: int,
    device: torch.device | str,
    batch_size: int = 512,
    progress: bool = True,
    video_frames: Iterator[tuple[Tensor, Tensor]] | None = None,
) -> FeatureCache:
    """Encode every frame of ``hf_table`` (a LeRobotDataset's arrow table) with the frozen ``backbone``.

    Images stored in the table (``dtype: image``) are decoded on a thread pool (OpenCV releases the GIL)
    while the backbone encodes. A video feature comes as ``video_frames``: one ``(absolute indices, uint8
    (T, 3, H, W))`` per episode (:meth:`OfflineFrames.video_episodes`), the next episode decoding while this
    one encodes.
    """
    index = torch.from_numpy(hf_table.column("index").to_numpy().astype(np.int64))
    n = len(index)
    grid = image_size // 4
    codes = torch.zeros((int(index.max()) + 1 if n else 0, grid, grid), dtype=torch.int16)
    was_training = backbone.training
    backbone.eval()
    fingerprint = backbone_fingerprint(backbone)
    bar = tqdm(total=n, desc="FLAP feature cache", unit="frame", disable=not progress)
    chunks = (_video_chunks(video_frames, batch_size) if video_frames is not None
              else _image_chunks(_image_column(hf_table, image_key), index, batch_size))
    for frames_index, images in chunks:  # uint8 (N, 3, H, W)
        x = resize_images(images.float().div_(255.0), image_size).to(device)
        codes[frames_index] = backbone.encode_codes(x).to("cpu", torch.int16)
        bar.update(len(frames_index))
    bar.close()
    backbone.train(was_training)
    logging.info(f"FLAP feature cache: {n} frames encoded (backbone {fingerprint}).")
    return FeatureCache(codes=codes, episode_end=episode_end, fingerprint=fingerprint)
