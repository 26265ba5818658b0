"""The frozen backbone's features of every dataset frame, computed once.

Once the VQ-VAE is frozen, FLAP's encoder, IQL and affordance stage never needs the images again: the
state, next state and relabeled goal of a sample become table lookups by absolute frame index. The cache
stores codebook indices (``(H/4)^2`` small integers per frame), from which the quantized features are an
embedding lookup. It is keyed by a fingerprint of the backbone's weights, so a changed backbone (a new
stage, a loaded checkpoint) means a rebuild.

A built cache is also kept on disk (``$LEROBOT_FLAP_CACHE``, default ``~/.cache/lerobot_flap/feature_cache``;
``off`` keeps none), keyed by the backbone's fingerprint, the image key and size, the selected frames and
the dataset's files (paths, sizes, modification times): fine-tuning a checkpoint, or a second latent stage
on the same VQ-VAE (``--policy.backbone.init_from``), reads the codes instead of decoding and encoding every
frame again. Rewriting the dataset changes its files' times, so a stale cache is never read.
"""

from __future__ import annotations

import hashlib
import logging
import os
from concurrent.futures import ThreadPoolExecutor
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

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


CACHE_DIR_ENV = "LEROBOT_FLAP_CACHE"


def cache_dir() -> Path | None:
    """Where built caches are kept (``$LEROBOT_FLAP_CACHE``); ``None`` when set to ``off``."""
    value = os.environ.get(CACHE_DIR_ENV, str(Path.home() / ".cache" / "lerobot_flap" / "feature_cache"))
    return None if value.strip().lower() in ("", "0", "off", "none") else Path(value).expanduser()


def cache_key(fingerprint: str, frames, *, image_key: str, image_size: int) -> str:
    """A name for the codes of ``frames`` (an :class:`OfflineFrames`) under the backbone ``fingerprint``."""
    h = hashlib.sha1(f"{fingerprint}|{image_key}|{image_size}".encode())
    h.update(frames.table.column("index").to_numpy().astype(np.int64).tobytes())
    root = Path(frames.meta.root)
    for sub in ("meta", "data", "videos"):
        for path in sorted((root / sub).rglob("*")):
            if path.is_file():
                stat = path.stat()
                h.update(f"{path.relative_to(root)}|{stat.st_size}|{stat.st_mtime_ns}".encode())
    return h.hexdigest()[:20]


def load_or_build_feature_cache(backbone, frames, *, image_key: str, image_size: int, device) -> FeatureCache:
    """:func:`build_feature_cache` of ``frames`` (an :class:`OfflineFrames`), read from :func:`cache_dir`
    when an earlier run built it for the same backbone and dataset files, and stored there otherwise (each
    process writes a file of its own and renames it into place, so ``accelerate launch`` ranks cannot
    clash)."""
    folder = cache_dir()
    fingerprint = backbone_fingerprint(backbone)
    path = None
    if folder is not None:
        path = folder / f"{cache_key(fingerprint, frames, image_key=image_key, image_size=image_size)}.pt"
        if path.exists():
            try:
                codes = torch.load(path, weights_only=True)["codes"]
            except Exception as e:  # torch.load fails in many ways on a damaged file: rebuild, don't crash
                logging.warning(f"FLAP feature cache: {path} is unreadable ({e}); encoding the frames again.")
            else:
                logging.info(f"FLAP feature cache: read from {path} (backbone {fingerprint}).")
                return FeatureCache(codes=codes, episode_end=frames.episode_end, fingerprint=fingerprint)
    video = frames.video_episodes(image_key) if frames.is_video(image_key) else None
    cache = build_feature_cache(backbone, frames.table, frames.episode_end, image_key=image_key,
                                image_size=image_size, device=device, video_frames=video)
    if path is not None:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            partial = path.with_suffix(f".{os.getpid()}.partial")
            torch.save({"codes": cache.codes, "fingerprint": fingerprint}, partial)
            os.replace(partial, path)
        except OSError as e:  # a read-only or full disk costs the next run a rebuild, not this one its work
            logging.warning(f"FLAP feature cache: could not keep it in {folder} ({e}); set {CACHE_DIR_ENV}.")
    return cache
