"""The episode-records file ``meta/flap_episodes.jsonl``: one JSON line per episode of a dataset written by
``lerobot-flap-collect`` (task, camera, appearance, seeds, when the noisy expert succeeded) or by
``lerobot-flap-convert-bridge`` (scene, source folder, task, missing cameras). This module is its only reader
and writer.

Select the target scene only (the paper's Target-Data ablation), for ``--dataset.episodes``::

    from lerobot_flap.data.episode_records import select_episodes
    select_episodes(root, camera="corner3")          # -> [2, 5, 8, ...]
"""

import json
from pathlib import Path

EPISODES_FILE = "meta/flap_episodes.jsonl"


def read_episode_records(root: str | Path, *, missing_ok: bool = False) -> list[dict]:
    """Every episode's record, in episode order; a clear error if the dataset has none (``[]`` with
    ``missing_ok``: a run that has not written any yet)."""
    path = Path(root) / EPISODES_FILE
    if not path.exists():
        if missing_ok:
            return []
        raise FileNotFoundError(f"{path} not found: was this dataset written by lerobot-flap-collect or "
                                "lerobot-flap-convert-bridge?")
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def write_episode_records(root: str | Path, records: list[dict]) -> None:
    """Replace the dataset's records with ``records`` (one per episode, in order)."""
    path = Path(root) / EPISODES_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(json.dumps(r) + "\n" for r in records))


def select_episodes(root: str | Path, **where) -> list[int]:
    """Episode indices whose record matches every ``field=value`` (e.g. ``task="push-v3", camera="corner"``)."""
    records = read_episode_records(root)
    unknown = set(where) - set(records[0]) if records else set()
    if unknown:
        raise ValueError(f"unknown fields {sorted(unknown)}; records have {sorted(records[0])}.")
    return [r["episode_index"] for r in records if all(r[k] == v for k, v in where.items())]
