import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
os.environ.setdefault("HF_HUB_OFFLINE", "1")

import pytest  # noqa: E402

from tests.helpers import TOY_REPO, make_toy_dataset  # noqa: E402


@pytest.fixture(scope="session")
def toy_root(tmp_path_factory):
    """Uneven episodes (one shorter than dt=15), two cameras: the dataset most tests train on."""
    root = tmp_path_factory.mktemp("data") / "toy"
    make_toy_dataset(root, repo_id=TOY_REPO, episode_lengths=(40, 32, 25, 12), n_cameras=2)
    return root


@pytest.fixture(scope="session")
def toy_dataset(toy_root):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset(TOY_REPO, root=toy_root)
