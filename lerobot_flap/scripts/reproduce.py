"""``lerobot-flap-reproduce``: the paper's comparisons at a size this machine can run, one resumable command.

    lerobot-flap-reproduce --config_path=configs/reproduce_cpu.json --output_dir=outputs/reproduce_cpu
    lerobot-flap-reproduce --config_path=configs/reproduce_cpu.json --output_dir=outputs/reproduce_cpu
    --resume=true

See :mod:`lerobot_flap.reproduce` for the stages; results land in ``<output_dir>/results.md``.
"""

from ..errors import entrypoint
from ..reproduce import ReproduceConfig, run


@entrypoint(
    resume_hint="finished stages are kept in OUTPUT_DIR/stages; continue with the same command and "
    "--resume=true (the interrupted stage starts over)."
)
def main(cfg: ReproduceConfig):
    run(cfg)
    print(f"results: {cfg.output_dir / 'results.md'}")


if __name__ == "__main__":
    main()
