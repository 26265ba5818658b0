import os
import tempfile

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
os.environ.setdefault("HF_HUB_OFFLINE", "1")
# feature caches kept on disk go to this run's own folder: no test reads another run's, none lands in ~/.cache
os.environ["LEROBOT_FLAP_CACHE"] = tempfile.mkdtemp(prefix="flap_feature_cache_")

import pytest  # noqa: E402

from tests.helpers import TOY_REPO, make_toy_dataset  # noqa: E402


@pytest.fixture(autouse=True)
def _same_random_start():
    """Every test draws from the same torch and numpy RNG state, whichever xdist worker runs it and after
    whichever tests: a failure on random inputs reproduces instead of coming and going."""
    import numpy as np
    import torch

    torch.manual_seed(0)
    np.random.seed(0)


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


@pytest.fixture(scope="session")
def metaworld_checkpoint(tmp_path_factory):
    """A tiny broad dataset (a MetaWorld task and a tabletop behaviour) from lerobot-flap-collect and a FLAP
    checkpoint trained on it."""
    from tests.helpers import SMALL_CLI, run_cli

    base = tmp_path_factory.mktemp("mw")
    root, out = base / "broad", base / "train"
    collected = run_cli(
        [
            "lerobot-flap-collect",
            "--repo_id=local/mw_tiny",
            f"--root={root}",
            "--tasks=[drawer-open-v3,tabletop-push-block]",
            "--cameras=[corner3]",
            "--episodes_per_pair=2",
            "--episode_length=40",
        ]
    )
    assert collected.returncode == 0, collected.stderr[-3000:]
    trained = run_cli(
        [
            "lerobot-train",
            "--policy.type=flap",
            "--dataset.repo_id=local/mw_tiny",
            f"--dataset.root={root}",
            f"--output_dir={out}",
            "--steps=30",
            "--save_freq=1000",
            "--policy.backbone.steps=10",
            *SMALL_CLI,
        ]
    )
    assert trained.returncode == 0, trained.stderr[-3000:]
    return {
        "root": root,
        "repo_id": "local/mw_tiny",
        "ckpt": out / "checkpoints" / "last" / "pretrained_model",
    }
