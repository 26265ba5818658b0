"""``lerobot-flap-reproduce``: the paper's comparisons at a size this machine can run, one resumable command.

    lerobot-flap-reproduce --config_path=configs/reproduce_cpu.json --output_dir=outputs/reproduce_cpu
    lerobot-flap-reproduce --config_path=configs/reproduce_cpu.json --output_dir=outputs/reproduce_cpu --resume=true

See :mod:`lerobot_flap.reproduce` for the stages; results land in ``<output_dir>/results.md``.
"""

import logging
import sys

from lerobot.configs import parser

from ..reproduce import ReproduceConfig, run
from ..utils import interrupt_exit_status, sigterm_as_interrupt


@parser.wrap()
def main(cfg: ReproduceConfig):
    try:
        with sigterm_as_interrupt():
            run(cfg)
    except KeyboardInterrupt as interrupt:
        logging.warning(f"Interrupted: finished stages are kept in {cfg.output_dir}/stages; continue with "
                        "--resume=true (the interrupted stage starts over).")
        sys.exit(interrupt_exit_status(interrupt))
    print(f"results: {cfg.output_dir / 'results.md'}")


if __name__ == "__main__":
    main()
