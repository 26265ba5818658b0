#!/bin/bash
# results/push_data's lever on the tabletop: push-puck 300 and reach 200 demonstrations (the other three
# behaviours 100, results/tabletop_hold's first 500 episodes), 60k latent steps, 50-episode evaluations.
# Usage (repository root): bash results/tabletop_push/run.sh WORKDIR
COLLECT=results/tabletop_push/collect.json REPO=local/tabletop_push \
PAIRS="tabletop-drawer-open@corner tabletop-drawer-close@corner tabletop-push-puck@corner tabletop-push-block@corner tabletop-reach@corner" \
    exec bash results/push_data/run.sh "$1"
