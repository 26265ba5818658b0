"""Which task, camera and appearance made each episode of a collected dataset (``meta/flap_episodes.jsonl``).

Select the target scene only (the paper's Target-Data ablation), for ``--dataset.episodes``::

    from lerobot_flap.data.scenes import select_episodes
    select_episodes(root, camera="corner3")          # -> [2, 5, 8, ...]
"""

from __future__ import annotations

import json
from pathlib import Path


def episode_records(root: str | Path) -> list[dict]:
    path = Path(root) / "meta" / "flap_episodes.jsonl"
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: was this dataset written by lerobot-flap-collect?")
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def select_episodes(root: str | Path, **where) -> list[int]:
    """Episode indices whose record matches every ``field=value`` (e.g. ``task="push-v3", camera="corner"``)."""
    records = episode_records(root)
    unknown = set(where) - set(records[0]) if records else set()
    if unknown:
        raise ValueError(f"unknown fields {sorted(unknown)}; records have {sorted(records[0])}.")
    return [r["episode_index"] for r in records if all(r[k] == v for k, v in where.items())]
