"""``lerobot-flap-diagnose``: offline checks of a FLAP checkpoint on held-out episodes (real-robot data).

    lerobot-flap-diagnose --policy.path=CKPT --dataset.repo_id=local/bridge --dataset.root=DIR \
        --episodes='[0,1,2]' --output=diagnostics.png

What is checked: :mod:`lerobot_flap.inspection.diagnostics`.
"""

from ..errors import entrypoint
from ..inspection.diagnostics import DiagnoseConfig, diagnose


@entrypoint()
def main(cfg: DiagnoseConfig):
    diagnose(cfg)


if __name__ == "__main__":
    main()
