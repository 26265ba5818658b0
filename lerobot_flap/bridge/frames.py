"""One raw JPEG frame to one stored frame, in memory, with its pixel counts for the image statistics.

A JPEG is decoded at the smallest of libjpeg's 1/2, 1/4, 1/8 scales that still holds the stored size in
both directions (as PIL's ``draft``), so 128 px frames decode from 320 x 240, then resized and re-encoded as
JPEG or lossless PNG; both are ``dtype: image`` columns LeRobot decodes alike. Going through LeRobot's
``add_frame`` instead would cost a PNG encode at zlib level 6 per frame (hard-coded in LeRobot 0.6.1), about
6x the decode. The episode's image statistics come from the pixel counts (``image_stats``: exact, over every
pixel); LeRobot's own would re-decode every stored frame and run a float32 histogram over all its pixels,
3-4x the time of the whole decode.
"""

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import cv2
import numpy as np
from lerobot.datasets.compute_stats import DEFAULT_QUANTILES

from .raw import BrokenTrajectory, Trajectory

REDUCED_READS = {
    1: cv2.IMREAD_COLOR,
    2: cv2.IMREAD_REDUCED_COLOR_2,
    4: cv2.IMREAD_REDUCED_COLOR_4,
    8: cv2.IMREAD_REDUCED_COLOR_8,
}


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


def transcode(
    src: Path | None, size: int, scale: int, suffix: str, params: list[int]
) -> tuple[dict, np.ndarray]:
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
    stats = {
        "min": present.argmax(axis=1),
        "max": 255 - present[:, ::-1].argmax(axis=1),
        "mean": mean,
        "std": std,
    }
    stats = {k: v.astype(np.float32) for k, v in stats.items()}
    cumulative = np.cumsum(hist, axis=1)
    for q in DEFAULT_QUANTILES:  # the first value whose cumulative count reaches q of the pixels, as LeRobot
        stats[f"q{int(q * 100):02d}"] = (cumulative < q * total[:, None]).sum(axis=1).astype(np.float64)
    stats = {k: (v / 255.0).reshape(3, 1, 1) for k, v in stats.items()}
    return {**stats, "count": np.array([n_frames])}


class EpisodeImages:
    """One trajectory's frames, queued on the pool to be transcoded, ready for LeRobot to write into its
    parquet files."""

    def __init__(
        self,
        pool: ThreadPoolExecutor,
        traj: Trajectory,
        cameras: list[int],
        size: int,
        suffix: str,
        params: list[int],
    ):
        self.futures = {}
        for k in cameras:
            present = k in traj.cameras
            scale = jpeg_scale(*traj.sizes[k], size) if present else 1
            self.futures[f"observation.images.image_{k}"] = [
                pool.submit(
                    transcode,
                    traj.path / f"images{k}" / f"im_{t}.jpg" if present else None,
                    size,
                    scale,
                    suffix,
                    params,
                )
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
