"""BridgeData V2 (raw) to LeRobotDataset: ``convert(ConvertBridgeConfig(...))``; see :mod:`.convert`."""

from .config import ConvertBridgeConfig
from .convert import convert

__all__ = ["ConvertBridgeConfig", "convert"]
