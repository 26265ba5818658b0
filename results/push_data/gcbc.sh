#!/bin/bash
# Goal-conditioned BC beside results/push_data's FLAP: the same backbone (its VQ-VAE, --policy.backbone.init_from)
# and 60000 latent steps with AWR weights all about 1 (--policy.iql.awr_beta=1000). Usage: bash results/push_data/gcbc.sh WORKDIR
exec bash results/push_data/variant.sh "$1" gcbc --policy.iql.awr_beta=1000
