"""A FLAP checkpoint and dataset episodes in its latent space: what the plan and diagnostic figures read."""

import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.policies.factory import get_policy_class, make_pre_post_processors

from ..args import DatasetArg
from ..data.images import resize_images
from ..errors import check, check_dataset_root, check_episodes, check_flap_checkpoint


def load_flap(path: str, device: str = "cpu", command: str = "this command"):
    """A FLAP checkpoint with its preprocessor, or a clear error if the checkpoint is another policy."""
    check_flap_checkpoint(path, command)
    policy = get_policy_class("flap").from_pretrained(path)
    policy.config.device = device
    policy.to(device).eval()
    pre, _ = make_pre_post_processors(policy.config, pretrained_path=str(path))
    return policy, pre


@torch.no_grad()
def encode_episode(
    policy, dataset: LeRobotDataset, episode: int
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(T, 3, S, S) images, (T, Z) mu_z and (T, F) VQ-VAE features of every frame of ``episode``."""
    key = policy.config.image_key
    eps = dataset.meta.episodes
    start, end = int(eps["dataset_from_index"][episode]), int(eps["dataset_to_index"][episode])
    device = policy.num_updates.device
    images = torch.stack([dataset[i][key] for i in range(start, end)])
    images = resize_images(images.float(), policy.config.image_size).to(device)
    feats = policy.backbone.features(images)
    return images.cpu(), policy.encoder(feats)[0].cpu(), feats.cpu()


def plan_episode(policy, z: torch.Tensor) -> tuple[torch.Tensor, list[int], list[float]]:
    """Subgoals (K, Z) from the episode's first frame to its last, the nearest frame to each and the
    distance."""
    device = policy.num_updates.device
    policy.reset()
    subgoals = policy.plan(z[:1].to(device), z[-1:].to(device))[0].cpu()
    dist = torch.cdist(subgoals, z)  # (K, T)
    return subgoals, dist.argmin(1).tolist(), dist.min(1).values.tolist()


def open_inputs(
    policy_path: str | None, device: str, data: DatasetArg, episodes: list[int] | int, flag: str, command: str
):
    """The checkpoint and the dataset, every check first: the path, the dataset, its camera, the episodes
    (``flag`` names the episode flag in errors)."""
    check_flap_checkpoint(policy_path, command)
    check_dataset_root(data.root)
    dataset = LeRobotDataset(data.repo_id, root=data.root)
    check_episodes(episodes, dataset.meta.total_episodes, flag)
    policy, pre = load_flap(policy_path, device, command)
    key = policy.config.image_key
    check(
        key in dataset.meta.camera_keys,
        "dataset.root",
        data.root,
        f"lacks the checkpoint's camera {key!r} (it has {dataset.meta.camera_keys}); pass the dataset it was "
        "trained on",
    )
    return policy, dataset
