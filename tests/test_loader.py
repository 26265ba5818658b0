"""FLAP's training frames: LeRobot's frames while the backbone trains, image-free batches afterwards,
switched across spawned, persistent loader workers as lerobot-train runs them."""

import pytest
import torch

from lerobot_flap.data.loader import FLAPTrainingFrames, images_no_longer_needed

KEYS = ["observation.images.image_0", "observation.images.image_1"]


@pytest.mark.parametrize("num_workers", [0, 2])
def test_switch_reaches_the_workers_and_batches_stay_whole(toy_dataset, num_workers):
    frames = FLAPTrainingFrames(toy_dataset)
    kwargs = dict(num_workers=num_workers)
    if num_workers:
        kwargs.update(multiprocessing_context="spawn", persistent_workers=True, prefetch_factor=2)
    loader = torch.utils.data.DataLoader(frames, batch_size=8, shuffle=True, **kwargs)
    it = iter(loader)
    first = next(it)
    assert all(first[k].shape[1:] == (3, 48, 48) for k in KEYS)
    images_no_longer_needed()
    later = []
    for _ in range(40):
        try:
            later.append(next(it))
        except StopIteration:
            it = iter(loader)
    for batch in later:  # a batch is either whole LeRobot frames or whole cheap frames
        has = [k in batch for k in KEYS]
        assert all(has) or not any(has)
    tail = later[-10:]  # after the prefetched batches drain, no images are decoded
    assert all(not any(k in b for k in KEYS) for b in tail)
    cheap = tail[-1]
    assert {"index", "episode_index", "action", "observation.state"} <= set(cheap)
    index = cheap["index"]
    for i, idx in enumerate(index.tolist()):
        assert torch.allclose(cheap["action"][i], toy_dataset[idx]["action"])


def test_wrapper_exposes_the_dataset(toy_dataset):
    frames = FLAPTrainingFrames(toy_dataset)
    assert len(frames) == len(toy_dataset)
    assert frames.meta is toy_dataset.meta and frames.num_episodes == toy_dataset.num_episodes


def test_video_cameras_give_the_codes_of_images_and_are_not_decoded_after_the_cache(tmp_path):
    """One dataset written both ways: the feature cache from decoded video frames holds the codes of the image
    path on at least 95% of the cells (the rest: codec loss moving a feature across a codebook boundary), and
    the image-free frames of the latent stage carry no video."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_flap.data.toy import make_toy_dataset
    from tests.helpers import make_small_policy

    codes = {}
    for video in (False, True):
        root = tmp_path / f"video_{video}"
        make_toy_dataset(root, repo_id="local/both", episode_lengths=(20, 13, 17), video=video)
        dataset = LeRobotDataset("local/both", root=root)
        torch.manual_seed(0)  # the same backbone for both
        policy, _, _ = make_small_policy(dataset)
        policy.num_updates.fill_(policy.config.backbone.steps)
        codes[video] = policy.feature_cache().codes
        frames = FLAPTrainingFrames(dataset)
        assert "observation.images.image_0" in frames[0]
        frames._images_needed.value = 0
        assert "observation.images.image_0" not in frames[0] and "action" in frames[0]
    assert codes[True].shape == codes[False].shape == (50, 12, 12)
    assert (codes[True] == codes[False]).float().mean() >= 0.95
