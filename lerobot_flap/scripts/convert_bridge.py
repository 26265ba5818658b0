"""``lerobot-flap-convert-bridge``: raw BridgeData V2 trajectories to a LeRobotDataset v3.

    lerobot-flap-convert-bridge --raw_dir=RAW --root=DIR [--image_size=256] [--num_processes=2] [--video=true]
    lerobot-flap-convert-bridge ... --resume=true     # continues an interrupted conversion

What is written and how: :mod:`lerobot_flap.bridge`.
"""

from lerobot.utils.utils import init_logging

from ..bridge import ConvertBridgeConfig, convert
from ..errors import entrypoint


@entrypoint(resume_hint="the converted episodes are kept; continue with the same command and --resume=true.")
def main(cfg: ConvertBridgeConfig):
    import datasets

    init_logging()  # LeRobot's console log (an imported library's handler made basicConfig a no-op)
    # one "Map" bar per episode from LeRobot's image embedding; ours suffices
    datasets.disable_progress_bars()
    convert(cfg)


if __name__ == "__main__":
    main()
