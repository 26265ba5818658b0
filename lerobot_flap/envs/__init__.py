"""FLAP's simulated targets: goal-image MetaWorld envs registered with LeRobot."""

from .configs import IMAGE_KEY, FLAPMetaWorldEnvConfig

__all__ = ["FLAPMetaWorldEnvConfig", "IMAGE_KEY"]
