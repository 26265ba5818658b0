"""LeRobot's own policy contract (its tests/policies/test_policies.py: get_policy_and_config_classes,
policy_defaults, save_and_load_pretrained), for ``flap``."""

import inspect

import torch
from lerobot.configs.types import FeatureType
from lerobot.policies.factory import get_policy_class, make_policy_config
from lerobot.utils.feature_utils import dataset_to_policy_features

import lerobot_flap  # noqa: F401  (registers "flap")


def _with_features(cfg, dataset):
    features = dataset_to_policy_features(dataset.meta.features)
    cfg.output_features = {k: ft for k, ft in features.items() if ft.type is FeatureType.ACTION}
    cfg.input_features = {k: ft for k, ft in features.items() if k not in cfg.output_features}
    return cfg


def test_get_policy_and_config_classes():
    policy_cls, cfg = get_policy_class("flap"), make_policy_config("flap")
    assert policy_cls.name == "flap"
    assert issubclass(cfg.__class__, inspect.signature(policy_cls.__init__).parameters["config"].annotation)


def test_policy_defaults(toy_dataset):
    policy = get_policy_class("flap")(_with_features(make_policy_config("flap", device="cpu"), toy_dataset))
    assert sum(p.numel() for p in policy.parameters()) > 0


def test_save_and_load_pretrained(toy_dataset, tmp_path):
    policy_cls = get_policy_class("flap")
    cfg = _with_features(make_policy_config("flap", device="cpu"), toy_dataset)
    policy = policy_cls(cfg)
    policy.save_pretrained(tmp_path / "flap")
    loaded = policy_cls.from_pretrained(tmp_path / "flap", config=cfg)
    torch.testing.assert_close(list(policy.parameters()), list(loaded.parameters()))
