"""Image helpers shared by the processor, the feature cache and the envs, so every path resizes alike."""

from __future__ import annotations

import cv2
import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor


def resize_images(images: Tensor, size: int) -> Tensor:
    """``(..., 3, H, W)`` float images in [0, 1] -> ``(..., 3, size, size)`` (antialiased bilinear)."""
    if images.shape[-2:] == (size, size):
        return images
    lead = images.shape[:-3]
    flat = images.reshape(-1, *images.shape[-3:]).float()
    out = F.interpolate(flat, size=(size, size), mode="bilinear", antialias=True, align_corners=False)
    return out.clamp(0.0, 1.0).reshape(*lead, 3, size, size)


def decode_png_bytes(data: bytes) -> np.ndarray:
    """PNG/JPEG bytes -> ``(H, W, 3)`` uint8 RGB."""
    bgr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError("could not decode an image (corrupt or not PNG/JPEG)")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
