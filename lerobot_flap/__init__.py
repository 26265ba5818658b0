"""lerobot-flap: FLAP (Fang et al., CoRL 2022) as a LeRobot policy plugin.

Importing this package registers the ``flap`` policy type with LeRobot (and makes ``lerobot-train``
hand FLAP its image-free loader once the backbone is frozen, see :mod:`lerobot_flap.data.loader`; FLAP's
own errors reaching the top of a program print as one line, see :mod:`lerobot_flap.errors`).
"""

from .configuration_flap import FLAPConfig
from .data.loader import install_dataset_hook
from .envs import FLAPMetaWorldEnvConfig  # registers --env.type=flap_metaworld
from .errors import install_excepthook
from .processor_flap import ResizeImagesProcessorStep  # registers the processor step by name

install_dataset_hook()
install_excepthook()  # FLAP's own errors print as one line in LeRobot's commands too

__all__ = ["FLAPConfig", "FLAPMetaWorldEnvConfig", "ResizeImagesProcessorStep"]
