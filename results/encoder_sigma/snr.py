"""What V and Q can see through the VIB's noise: for each checkpoint, over 4,000 frames of its training data
(read from the feature cache its run left in ~/.cache/lerobot_flap/feature_cache), the mean distance of mu_z
from its mean over frames, the mean step of mu_z from a frame to the next, and the norm of a sample's noise
(sigma_z over the latent dims), for the trained encoder and for a freshly initialized one.

python results/encoder_sigma/snr.py CKPT [CKPT ...] [--init_log_std=X ...]
"""

import sys
from pathlib import Path

import torch

from lerobot_flap.configuration_flap import EncoderConfig
from lerobot_flap.data.feature_cache import backbone_fingerprint, cache_dir
from lerobot_flap.modeling_flap import FLAPPolicy, _fixed_sample
from lerobot_flap.nets import VIBEncoder


def codes_for(fingerprint: str) -> torch.Tensor:
    for path in sorted(cache_dir().glob("*.pt")):
        cache = torch.load(path, weights_only=True)
        if cache.get("fingerprint") == fingerprint:
            return cache["codes"]
    raise SystemExit(f"no feature cache in {cache_dir()} for backbone {fingerprint}: train on its data first")


def stats(encoder: VIBEncoder, now: torch.Tensor, after: torch.Tensor) -> str:
    mu, log_std = encoder(now)
    spread = (mu - mu.mean(0)).norm(dim=-1).mean()
    step = (mu - encoder(after)[0]).norm(dim=-1).mean()
    noise = log_std.exp().pow(2).sum(-1).sqrt().mean()
    return f"|mu - mean| {spread:6.3f}   |mu_t - mu_t+1| {step:6.3f}   noise norm {noise:6.3f}"


@torch.no_grad()
def main(args: list[str]) -> None:
    inits = [float(a.split("=", 1)[1]) for a in args if a.startswith("--init_log_std=")] or [0.0]
    for ckpt in [a for a in args if not a.startswith("--")]:
        policy = FLAPPolicy.from_pretrained(ckpt).eval()
        codes = codes_for(backbone_fingerprint(policy.backbone))
        # frames with a successor (about one pair in 150 crosses into the next episode)
        pick = _fixed_sample(torch.arange(len(codes)) + 1 < len(codes), 4000)
        now = policy.backbone.features_from_codes(codes[pick])
        after = policy.backbone.features_from_codes(codes[pick + 1])
        name = "/".join(Path(ckpt).parts[-5:-3])  # WORK/run_NAME
        print(f"{name:>16} trained           {stats(policy.encoder, now, after)}")
        for init in inits:
            torch.manual_seed(0)
            cfg = EncoderConfig(**{**vars(policy.config.encoder), "init_log_std": init})
            fresh = VIBEncoder(now.shape[-1], cfg)
            fresh.set_input_statistics(now)
            print(f"{name:>16} fresh, init {init:4.1f} {stats(fresh, now, after)}")


if __name__ == "__main__":
    main(sys.argv[1:])
