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
