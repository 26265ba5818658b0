"""``lerobot-flap-plan``: look at FLAP's plans and its lossy representation on dataset episodes.

    lerobot-flap-plan --policy.path=CKPT --dataset.repo_id=local/mw_broad --dataset.root=DIR --episode=0 \
        --output=plan.png          # also writes plan_tsne.png

The figures: :mod:`lerobot_flap.inspection.plans`.
"""

from ..errors import entrypoint
from ..inspection.plans import PlanConfig, plan_figures


@entrypoint()
def main(cfg: PlanConfig):
    plan_figures(cfg)


if __name__ == "__main__":
    main()
