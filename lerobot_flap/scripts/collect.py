"""``lerobot-flap-collect``: broad, reward-free offline data from the scripted experts.

    lerobot-flap-collect --config_path=configs/collect_broad.json --root=DIR
    lerobot-flap-collect --config_path=configs/collect_broad.json --root=DIR --resume=true   # after an
    interrupt

What is collected and recorded: :mod:`lerobot_flap.collect`.
"""

from lerobot.utils.utils import init_logging

from ..collect import CollectConfig, collect
from ..errors import entrypoint


@entrypoint(resume_hint="the completed episodes are kept; continue with the same command and --resume=true.")
def main(cfg: CollectConfig):
    import datasets

    init_logging()  # LeRobot's console log (an imported library's handler made basicConfig a no-op)
    datasets.disable_progress_bars()  # one "Map" bar per saved episode from LeRobot's writer; ours suffices
    collect(cfg)


if __name__ == "__main__":
    main()
