"""FLAP's networks, one module each: the VQ-VAE backbone, the VIB encoder, the IQL heads, the affordance
CVAE."""

from .affordance import AffordanceCVAE
from .encoder import VIBEncoder
from .iql import GaussianActor, TwinQ, ValueNet
from .mlp import mlp
from .vqvae import VQVAE

__all__ = ["VQVAE", "VIBEncoder", "TwinQ", "ValueNet", "GaussianActor", "AffordanceCVAE", "mlp"]
