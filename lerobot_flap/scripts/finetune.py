"""``lerobot-flap-finetune``: online fine-tuning of a pre-trained FLAP checkpoint with planned subgoals.

    lerobot-flap-finetune --policy.path=CKPT --dataset.repo_id=local/mw_broad --dataset.root=DIR \
        --env.type=flap_metaworld --env.task=drawer-open-v3 --env.camera=corner3 \
        --online_episodes=200 --eval_every=10 --batch_size=256 --output_dir=outputs/ft_drawer \
        --policy.push_to_hub=false
    lerobot-flap-finetune ... --resume=true      # continues an interrupted run where it stopped
    lerobot-flap-finetune ... --candidates='[CKPT_B]'  # fine-tunes whichever of CKPT and CKPT_B the reward
                                                    # toward the goal fired in most of 10 exploring episodes

The loop, its checkpoints and logs: :mod:`lerobot_flap.online.loop`; the choice among candidates:
:mod:`lerobot_flap.online.selection`.
"""

from lerobot.utils.utils import init_logging

from ..errors import entrypoint
from ..online.config import FinetuneConfig
from ..online.loop import finetune


@entrypoint(resume_hint="the last checkpoint is kept; continue with the same command and --resume=true.")
def main(cfg: FinetuneConfig):
    init_logging()  # LeRobot's console log (an imported library's handler made basicConfig a no-op)
    finetune(cfg)


if __name__ == "__main__":
    main()
