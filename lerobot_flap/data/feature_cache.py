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
from dataclasses import dataclass

import numpy as np
import pyarrow as pa
import torch
from torch import Tensor
from tqdm import tqdm

from .images import decode_png_bytes, resize_images, uint8_hwc_to_float_chw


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
) -> FeatureCache:
    """Encode every frame of ``hf_table`` (a LeRobotDataset's arrow table) with the frozen ``backbone``.

    PNG decoding runs on a thread pool (OpenCV releases the GIL) while the backbone encodes.
    """
    column = _image_column(hf_table, image_key)
    index = torch.from_numpy(hf_table.column("index").to_numpy().astype(np.int64))
    n = len(index)
    grid = image_size // 4
    codes = torch.zeros((int(index.max()) + 1 if n else 0, grid, grid), dtype=torch.int16)
    was_training = backbone.training
    backbone.eval()
    fingerprint = backbone_fingerprint(backbone)
    bar = tqdm(total=n, desc="FLAP feature cache", unit="frame", disable=not progress)
    with ThreadPoolExecutor(max_workers=2) as pool:
        for start in range(0, n, batch_size):
            chunk = column.slice(start, batch_size).to_pylist()
            images = np.stack(list(pool.map(lambda c: decode_png_bytes(c["bytes"]), chunk)))
            x = resize_images(uint8_hwc_to_float_chw(images), image_size).to(device)
            codes[index[start : start + len(chunk)]] = backbone.encode_codes(x).to("cpu", torch.int16)
            bar.update(len(chunk))
    bar.close()
    backbone.train(was_training)
    logging.info(f"FLAP feature cache: {n} frames encoded (backbone {fingerprint}).")
    return FeatureCache(codes=codes, episode_end=episode_end, fingerprint=fingerprint)
