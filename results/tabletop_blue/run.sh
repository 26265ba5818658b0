#!/bin/bash
# results/tabletop_lift's recipe (the same collection sizes and seeds, the same 63k-step pre-training) with one
# change: the puck is blue (it was MetaWorld's wood texture, brown on the brown table). Then lerobot-eval on
# the five behaviours. Each stage is reused when finished (see results/push_data/run.sh).
# Usage (repository root): bash results/tabletop_blue/run.sh WORKDIR; then
#     CKPT=WORKDIR/run/checkpoints/063000/pretrained_model bash results/tabletop_lift/tasks.sh WORKDIR
set -euo pipefail
W=$1
COLLECT=results/tabletop_blue/collect.json REPO=local/tabletop_blue \
PAIRS="tabletop-drawer-open@corner tabletop-drawer-close@corner tabletop-push-puck@corner \
tabletop-push-block@corner tabletop-reach@corner" \
    exec bash results/push_data/run.sh "$W"
