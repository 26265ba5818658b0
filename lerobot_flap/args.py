"""Argument groups the ``lerobot-flap-*`` commands share (``--policy.path``, ``--dataset.*``)."""

from dataclasses import dataclass


@dataclass
class PolicyPath:
    path: str | None = None  # a checkpoint's pretrained_model folder or a hub id
    device: str = "cpu"  # the torch device to run it on (cpu, cuda, mps)


@dataclass
class DatasetArg:
    repo_id: str = "local/mw_broad"  # the dataset's repo id
    root: str | None = None  # the dataset's folder (default: LeRobot's cache, HF_LEROBOT_HOME/repo_id)


@dataclass
class EpisodesDatasetArg(DatasetArg):
    episodes: list[int] | None = None  # the episodes to use (default: all)
