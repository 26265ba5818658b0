"""How a MetaWorld scene looks to FLAP: fast small renders, the camera's orientation, appearance variants."""

from __future__ import annotations

import numpy as np

CAMERAS = ("topview", "corner", "corner2", "corner3", "behindGripper", "gripperPOV")
UPSIDE_DOWN = {"corner", "corner2", "corner3"}  # these MetaWorld cameras render rotated by 180 degrees


def configure_fast_rendering(model) -> None:
    """No shadows, multisampling or reflections: 2x the render rate of software GL at small sizes."""
    model.vis.quality.shadowsize = 0
    model.vis.quality.offsamples = 0
    model.light_castshadow[:] = 0
    model.mat_reflectance[:] = 0


def upright(image: np.ndarray, camera: str) -> np.ndarray:
    """The rendered ``(H, W, 3)`` image turned upright (what the collector stores and the env returns)."""
    return np.ascontiguousarray(image[::-1, ::-1]) if camera in UPSIDE_DOWN else image


def apply_appearance(model, base_rgba: np.ndarray, appearance: int) -> None:
    """Recolour every material: ``appearance < 0`` restores MetaWorld's look; ``k >= 0`` is the k-th
    variant (a fixed random tint per material, repeatable across processes)."""
    if appearance < 0:
        model.mat_rgba[:] = base_rgba
        return
    rng = np.random.default_rng(10_007 + appearance)
    tint = rng.uniform(0.45, 1.25, size=(len(base_rgba), 3))
    model.mat_rgba[:, :3] = np.clip(base_rgba[:, :3] * tint, 0.0, 1.0)
    model.mat_rgba[:, 3] = base_rgba[:, 3]
