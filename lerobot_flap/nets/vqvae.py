"""The VQ-VAE backbone (van den Oord et al. 2017), as PTP and FLAP use it: images -> a 4x downsampled grid
of codebook vectors. FLAP trains it first with the reconstruction / codebook / commitment loss, then
freezes it; the lossy encoder reads its quantized features.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from ..configuration_flap import BackboneConfig


class _Residual(nn.Module):
    def __init__(self, channels: int, hidden: int):
        super().__init__()
        self.block = nn.Sequential(
            nn.ReLU(), nn.Conv2d(channels, hidden, 3, padding=1), nn.ReLU(), nn.Conv2d(hidden, channels, 1)
        )

    def forward(self, x: Tensor) -> Tensor:
        return x + self.block(x)


def _residual_stack(channels: int, hidden: int, n: int) -> nn.Sequential:
    return nn.Sequential(*[_Residual(channels, hidden) for _ in range(n)], nn.ReLU())


class VQVAE(nn.Module):
    """Conv encoder -> nearest-codebook quantization -> conv decoder.

    Shapes: images ``(B, 3, H, W)`` in [0, 1]; codes ``(B, H/4, W/4)`` int; features
    ``(B, D * H/4 * W/4)`` (the quantized vectors, channel-first, flattened).
    """

    def __init__(self, cfg: BackboneConfig):
        super().__init__()
        h, r, d = cfg.hidden_channels, cfg.residual_channels, cfg.embedding_dim
        self.commitment_cost = cfg.commitment_cost
        self.encoder = nn.Sequential(
            nn.Conv2d(3, max(h // 2, 1), 4, stride=2, padding=1),
            nn.ReLU(),
            nn.Conv2d(max(h // 2, 1), h, 4, stride=2, padding=1),
            nn.ReLU(),
            nn.Conv2d(h, h, 3, padding=1),
            _residual_stack(h, r, cfg.num_residual_layers),
            nn.Conv2d(h, d, 1),
        )
        self.codebook = nn.Embedding(cfg.num_embeddings, d)
        self.codebook.weight.data.uniform_(-1.0 / cfg.num_embeddings, 1.0 / cfg.num_embeddings)
        # Codebook restarts (as in Jukebox, Dhariwal et al. 2020) against codebook collapse: codes whose
        # running usage falls to ~0 are moved onto encoder outputs of the current batch.
        self.register_buffer("code_usage", torch.zeros(cfg.num_embeddings))
        self.register_buffer("codebook_initialized", torch.zeros((), dtype=torch.bool))
        self.decoder = nn.Sequential(
            nn.Conv2d(d, h, 3, padding=1),
            _residual_stack(h, r, cfg.num_residual_layers),
            nn.ConvTranspose2d(h, max(h // 2, 1), 4, stride=2, padding=1),
            nn.ReLU(),
            nn.ConvTranspose2d(max(h // 2, 1), 3, 4, stride=2, padding=1),
        )

    def _nearest_codes(self, z_e: Tensor) -> Tensor:
        """``(B, D, h, w)`` encoder output -> ``(B, h, w)`` indices of the nearest codebook vectors."""
        flat = z_e.permute(0, 2, 3, 1).reshape(-1, z_e.shape[1])  # (B*h*w, D)
        dist = (
            flat.pow(2).sum(1, keepdim=True)
            - 2 * flat @ self.codebook.weight.t()
            + self.codebook.weight.pow(2).sum(1)[None]
        )
        return dist.argmin(1).view(z_e.shape[0], *z_e.shape[2:])

    def embed(self, codes: Tensor) -> Tensor:
        """``(..., h, w)`` indices -> ``(..., D, h, w)`` codebook vectors."""
        return self.codebook(codes.long()).movedim(-1, -3)

    @torch.no_grad()
    def encode_codes(self, images: Tensor) -> Tensor:
        """``(B, 3, H, W)`` images in [0, 1] -> ``(B, H/4, W/4)`` codebook indices."""
        return self._nearest_codes(self.encoder(images - 0.5))

    def features_from_codes(self, codes: Tensor) -> Tensor:
        """``(..., h, w)`` indices -> ``(..., D*h*w)`` flattened quantized features (what the VIB reads)."""
        return self.embed(codes).flatten(-3)

    def features(self, images: Tensor) -> Tensor:
        """``(B, 3, H, W)`` images -> ``(B, D*h*w)`` quantized features (no gradient: the backbone is
        frozen)."""
        return self.features_from_codes(self.encode_codes(images))

    @torch.no_grad()
    def _restart_dead_codes(self, z_e: Tensor, codes: Tensor, decay: float = 0.99) -> None:
        flat = z_e.permute(0, 2, 3, 1).reshape(-1, z_e.shape[1])  # (B*h*w, D)
        counts = torch.bincount(codes.flatten(), minlength=self.codebook.num_embeddings).float()
        if not self.codebook_initialized:
            self.code_usage.fill_(1.0)
            dead = torch.ones_like(counts, dtype=torch.bool)
            self.codebook_initialized.fill_(True)
        else:
            self.code_usage.mul_(decay).add_(counts / counts.sum() * len(counts), alpha=1 - decay)
            dead = self.code_usage < 1e-3
        n_dead = int(dead.sum())
        if n_dead:
            pick = torch.randint(len(flat), (n_dead,), device=flat.device)
            self.codebook.weight.data[dead] = flat[pick] + 1e-3 * torch.randn_like(flat[pick])
            self.code_usage[dead] = 1.0
        dist = torch.distributed
        if dist.is_available() and dist.is_initialized():
            # Each rank restarts from its own batch; keep rank 0's codebook so DDP replicas stay identical.
            dist.broadcast(self.codebook.weight.data, src=0)
            dist.broadcast(self.code_usage, src=0)

    def loss(self, images: Tensor) -> tuple[Tensor, dict[str, float]]:
        """VQ-VAE objective on ``(B, 3, H, W)`` images: reconstruction + codebook + commitment (VQ-VAE Eq.
        3)."""
        z_e = self.encoder(images - 0.5)
        if self.training:
            self._restart_dead_codes(z_e.detach(), self._nearest_codes(z_e.detach()))
        codes = self._nearest_codes(z_e.detach())
        z_q = self.embed(codes)
        codebook_loss = F.mse_loss(z_q, z_e.detach())
        commitment_loss = F.mse_loss(z_e, z_q.detach())
        z_st = z_e + (z_q - z_e).detach()  # straight-through estimator
        recon = self.decoder(z_st) + 0.5
        recon_loss = F.mse_loss(recon, images)
        loss = recon_loss + codebook_loss + self.commitment_cost * commitment_loss
        usage = torch.bincount(codes.flatten(), minlength=self.codebook.num_embeddings).float()
        probs = usage / usage.sum()
        perplexity = torch.exp(-(probs * (probs + 1e-10).log()).sum())
        return loss, {
            "backbone/recon": recon_loss.item(),
            "backbone/codebook": codebook_loss.item(),
            "backbone/commitment": commitment_loss.item(),
            "backbone/perplexity": perplexity.item(),
        }
