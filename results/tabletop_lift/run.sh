#!/bin/bash
# results/tabletop_push's recipe (its collection: push-puck 300, reach 200, the other behaviours 100 episodes;
# its 63k-step pre-training) with one change: the tabletop expert's retreat (after each behaviour it lets go
# and lifts the hand clear, e1a9fcd). Then lerobot-eval on the five behaviours. Each stage is reused when
# finished: the collection resumes, training is skipped once its last checkpoint exists.
# Usage (repository root): bash results/tabletop_lift/run.sh WORKDIR
set -euo pipefail
W=$1 BIN=.venv/bin
COLLECT=results/tabletop_lift/collect.json REPO=local/tabletop_lift \
PAIRS="tabletop-drawer-open@corner tabletop-drawer-close@corner tabletop-push-puck@corner \
tabletop-push-block@corner tabletop-reach@corner" \
    exec bash results/push_data/run.sh "$W"
