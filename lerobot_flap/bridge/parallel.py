"""``--num_processes``: processes convert contiguous shares of the raw tree into datasets of their own,
merged in the raw tree's order by LeRobot's ``aggregate_datasets`` (LeRobot's writer runs in one thread per
process)."""

import json
import logging
import multiprocessing
import shutil
import time
from pathlib import Path

import numpy as np

from ..data.episode_records import read_episode_records, write_episode_records
from ..errors import RunFailed
from ..utils import interrupts_deferred, sigterm_as_interrupt
from .config import SKIPPED_FILE, ConvertBridgeConfig
from .writer import convert_part


def _part_worker(cfg, raw_dir, part_root, todo, cameras, handled, skipped) -> None:
    """One process of ``--num_processes``: converts its share into a dataset of its own, counting the
    trajectories it handled and skipped in the shared ``handled`` and ``skipped`` for the parent's bar."""
    import datasets

    datasets.disable_progress_bars()
    logging.basicConfig(level=logging.WARNING)

    def progress(n_episodes: int, n_skipped: int) -> None:
        handled.value, skipped.value = n_episodes + n_skipped, n_skipped

    with sigterm_as_interrupt():
        try:
            convert_part(cfg, raw_dir, part_root, todo, cameras, [], progress)
        except KeyboardInterrupt:  # a second interrupt after the part was finalized
            pass


def convert_in_parts(
    cfg: ConvertBridgeConfig,
    raw_dir: Path,
    root: Path,
    todo: list[Path],
    cameras: list[int],
    records: list[dict],
    bar,
) -> dict[str, str]:
    """``--num_processes`` processes convert contiguous shares of ``todo`` into datasets of their own,
    merged into ``root`` (after its existing episodes, in the raw tree's order) by LeRobot's
    ``aggregate_datasets``; interrupted, the finished episodes of every share are merged."""
    parts_dir = root.parent / f".{root.name}.parts"
    shutil.rmtree(parts_dir, ignore_errors=True)  # a share left by a killed run: its episodes are redone
    shares = [
        list(s) for s in np.array_split(np.array(todo, dtype=object), min(cfg.num_processes, len(todo)))
    ]
    ctx = multiprocessing.get_context("spawn")
    handled = [ctx.Value("i", 0) for _ in shares]
    skipped_counts = [ctx.Value("i", 0) for _ in shares]
    procs = [
        ctx.Process(target=_part_worker, args=(cfg, raw_dir, parts_dir / f"part-{i}", share, cameras, h, s))
        for i, (share, h, s) in enumerate(zip(shares, handled, skipped_counts, strict=True))
    ]
    for p in procs:
        p.start()
    interrupted = None
    try:
        while any(p.is_alive() for p in procs):
            time.sleep(0.2)
            bar.n = bar.initial + sum(h.value for h in handled)
            bar.set_postfix(
                processes=sum(p.is_alive() for p in procs), skipped=sum(s.value for s in skipped_counts)
            )
    except KeyboardInterrupt as interrupt:
        logging.warning("Interrupted: merging the episodes converted so far.")
        interrupted = interrupt
        for p in procs:
            p.terminate()  # SIGTERM: each finalizes its share
    finally:
        with interrupts_deferred(reraise=False):
            for p in procs:
                p.join()
            skipped = _merge_parts(cfg, root, [parts_dir / f"part-{i}" for i in range(len(shares))], records)
            shutil.rmtree(parts_dir, ignore_errors=True)
    if interrupted:
        raise interrupted
    failed = [p.exitcode for p in procs if p.exitcode != 0]
    if failed:
        raise RunFailed(
            f"{len(failed)} conversion process(es) failed (exit codes {failed}, their errors are "
            "above); the episodes converted so far are merged, --resume=true continues."
        )
    return skipped


def _merge_parts(
    cfg: ConvertBridgeConfig, root: Path, parts: list[Path], records: list[dict]
) -> dict[str, str]:
    """Aggregate ``root`` (if it holds episodes) and the shares into ``root``, with their records."""
    from lerobot.datasets.aggregate import aggregate_datasets

    skipped: dict[str, str] = {}
    done_parts, merged = [], list(records)
    for part in parts:
        if (part / SKIPPED_FILE).exists():
            skipped.update(json.loads((part / SKIPPED_FILE).read_text()))
        part_records = read_episode_records(part, missing_ok=True)
        if part_records and (part / "meta" / "info.json").exists():
            done_parts.append(part)
            merged += [{**r, "episode_index": len(merged) + i} for i, r in enumerate(part_records)]
    if done_parts:
        sources = ([root] if records else []) + done_parts
        fresh = root.with_name(f".{root.name}.merging")
        shutil.rmtree(fresh, ignore_errors=True)
        aggregate_datasets([cfg.repo_id] * len(sources), cfg.repo_id, roots=sources, aggr_root=fresh)
        write_episode_records(fresh, merged)
        if root.exists():
            old = root.with_name(f".{root.name}.old")
            root.rename(old)
            fresh.rename(root)
            shutil.rmtree(old)
        else:
            fresh.rename(root)
    return skipped
