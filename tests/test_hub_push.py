"""``--policy.repo_id=...`` pushes through LeRobot's own hub path; only the HTTP boundary is replaced."""

import draccus
import huggingface_hub
import huggingface_hub.repocard
import pytest
from lerobot.configs.train import TrainPipelineConfig
from lerobot.scripts.lerobot_train import train

from tests.helpers import SMALL_CLI, TOY_REPO


class _FakeCommit:
    def __init__(self, repo_id):
        self.repo_url = type("U", (), {"url": f"https://hub.invalid/{repo_id}"})()


def test_push_uploads_config_weights_processors_and_card(toy_root, tmp_path, monkeypatch):
    uploads: list[tuple[str, set[str]]] = []

    def create_repo(self, repo_id, **kwargs):
        return type("R", (), {"repo_id": repo_id})()

    def upload_folder(self, *, repo_id, folder_path, **kwargs):
        uploads.append(
            (repo_id, {p.name for p in __import__("pathlib").Path(folder_path).rglob("*") if p.is_file()})
        )
        return _FakeCommit(repo_id)

    monkeypatch.setattr(huggingface_hub.HfApi, "create_repo", create_repo)
    monkeypatch.setattr(huggingface_hub.HfApi, "upload_folder", upload_folder)
    monkeypatch.setattr(huggingface_hub.repocard.RepoCard, "validate", lambda self, repo_type=None: None)
    args = [a for a in SMALL_CLI if not a.startswith("--policy.push_to_hub")] + [
        "--policy.type=flap",
        f"--dataset.repo_id={TOY_REPO}",
        f"--dataset.root={toy_root}",
        f"--output_dir={tmp_path / 'run'}",
        "--steps=16",
        "--save_freq=1000",
        "--policy.backbone.steps=8",
        "--policy.repo_id=user/flap_toy",
    ]
    cfg = draccus.parse(TrainPipelineConfig, args=args)
    train(cfg)
    assert {repo for repo, _ in uploads} == {"user/flap_toy"}
    files = set().union(*(names for _, names in uploads))
    for name in [
        "config.json",
        "model.safetensors",
        "README.md",
        "train_config.json",
        "policy_preprocessor.json",
        "policy_postprocessor.json",
    ]:
        assert name in files, (name, files)
    assert any(n.startswith("policy_preprocessor_step_") and n.endswith(".safetensors") for n in files)


def test_push_without_repo_id_is_refused_before_training(toy_root, tmp_path):
    args = [a for a in SMALL_CLI if not a.startswith("--policy.push_to_hub")] + [
        "--policy.type=flap",
        f"--dataset.repo_id={TOY_REPO}",
        f"--dataset.root={toy_root}",
        f"--output_dir={tmp_path / 'run'}",
        "--steps=4",
    ]
    cfg = draccus.parse(TrainPipelineConfig, args=args)
    with pytest.raises(ValueError, match="repo_id"):
        cfg.validate()
