"""lerobot-flap: FLAP (Fang et al., CoRL 2022) as a LeRobot policy plugin.

Importing this package registers the ``flap`` policy type with LeRobot (and makes ``lerobot-train``
hand FLAP its image-free loader once the backbone is frozen, see :mod:`lerobot_flap.data.loader`).
"""

from .configuration_flap import FLAPConfig
from .data.loader import install_dataset_hook
from .envs import FLAPMetaWorldEnvConfig  # registers --env.type=flap_metaworld
from .processor_flap import ResizeImagesProcessorStep  # registers the processor step by name

install_dataset_hook()

__all__ = ["FLAPConfig", "FLAPMetaWorldEnvConfig", "ResizeImagesProcessorStep"]
