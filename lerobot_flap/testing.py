"""Small fixtures the tests and the benchmarks share: tiny FLAP configs and policies, the toy dataset, and
lerobot-train's inner loop in process (``train``, ``train_step``). Nothing here is used by a command."""

import torch

from .configuration_flap import AffordanceConfig, BackboneConfig, EncoderConfig, FLAPConfig, IQLConfig
from .data.toy import make_toy_dataset

TOY_REPO = "local/flap_toy"

__all__ = ["TOY_REPO", "make_toy_dataset", "small_config", "make_small_policy", "train", "train_step"]


def small_config(**overrides) -> FLAPConfig:
    kwargs = dict(
        device="cpu",
        push_to_hub=False,
        backbone=BackboneConfig(hidden_channels=16, residual_channels=16, num_residual_layers=1, steps=20),
        encoder=EncoderConfig(latent_dim=16, hidden_dims=[64, 64]),
        iql=IQLConfig(hidden_dims=[64, 64]),
        affordance=AffordanceConfig(hidden_dims=[64, 64], dt=15),
    )
    kwargs.update(overrides)
    return FLAPConfig(**kwargs)


def make_small_policy(dataset, **overrides):
    from lerobot.policies.factory import make_policy, make_pre_post_processors

    cfg = small_config(**overrides)
    policy = make_policy(cfg, ds_meta=dataset.meta)
    pre, post = make_pre_post_processors(cfg, dataset_stats=dataset.meta.stats)
    return policy, pre, post


def train(policy, pre, dataset, steps: int, batch_size: int = 32, seed: int = 0, lr: float | None = None):
    """lerobot-train's inner loop (preprocess, forward, backward, step, update); returns the info dicts."""
    from lerobot.datasets import EpisodeAwareSampler

    torch.manual_seed(seed)
    optimizer = policy.config.get_optimizer_preset().build(policy.get_optim_params())
    if lr is not None:
        for group in optimizer.param_groups:
            group["lr"] = lr
    sampler = EpisodeAwareSampler(
        dataset.meta.episodes["dataset_from_index"],
        dataset.meta.episodes["dataset_to_index"],
        drop_n_last_frames=policy.config.drop_n_last_frames,
        shuffle=True,
        seed=seed,
    )
    loader = torch.utils.data.DataLoader(dataset, batch_size=batch_size, sampler=sampler)
    infos, it = [], iter(loader)
    for _ in range(steps):
        try:
            batch = next(it)
        except StopIteration:
            it = iter(loader)
            batch = next(it)
        loss, info = train_step(policy, pre, optimizer, batch, dataset.meta.camera_keys)
        infos.append(info | {"loss": loss.item()})
    return infos


def train_step(policy, pre, optimizer, batch: dict, camera_keys) -> tuple[torch.Tensor, dict]:
    """One of lerobot-train's updates: uint8 frames to [0, 1], preprocess, forward, backward, step, update."""
    for key in camera_keys:
        if key in batch and batch[key].dtype == torch.uint8:
            batch[key] = batch[key].float() / 255.0
    loss, info = policy.forward(pre(batch))
    optimizer.zero_grad()
    loss.backward()
    optimizer.step()
    policy.update()
    return loss, info
