"""Small helpers shared by the long-running entry points."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import time
from collections.abc import Callable, Sequence
from pathlib import Path

# the environment of processes run side by side, one per core: torch's default of a thread per core in each
# would have them contend for the cores (two lerobot-eval runs took 122 s so on 2 cores, 37 s on one thread)
ONE_THREAD = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


class Terminated(KeyboardInterrupt):
    """SIGTERM turned into an interrupt (a ``KeyboardInterrupt``, so ``except KeyboardInterrupt`` catches
    both)."""


def _raise_interrupt(signum, frame):
    raise Terminated


def interrupt_exit_status(interrupt: KeyboardInterrupt) -> int:
    """What a shell expects from a run stopped by a signal: 143 for SIGTERM, 130 for SIGINT (Ctrl-C)."""
    return 143 if isinstance(interrupt, Terminated) else 130


@contextlib.contextmanager
def sigterm_as_interrupt():
    """Within the block, SIGTERM (``kill``) raises KeyboardInterrupt like Ctrl-C does, so a long run's
    ``except KeyboardInterrupt`` / ``finally`` leave valid outputs either way."""
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def interrupts_deferred(reraise: bool = True):
    """Within the block, Ctrl-C and SIGTERM wait until it ends and then raise KeyboardInterrupt (unless not
    ``reraise``): an episode is written whole (data, stats, metadata, our records) or not at all, and a
    second Ctrl-C cannot break the finalization of an interrupted run."""
    caught = []
    previous = {
        s: signal.signal(s, lambda signum, frame: caught.append(signum))
        for s in (signal.SIGINT, signal.SIGTERM)
    }
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        if caught and reraise:
            raise Terminated if signal.SIGTERM in caught else KeyboardInterrupt


def run_side_by_side(
    jobs: Sequence[tuple[list[str], Path]],
    at_once: int = 0,
    on_exit: Callable[[int, int, float], None] | None = None,
) -> None:
    """Run ``jobs`` (a command and its log file each) at most ``at_once`` at a time (0: one per CPU core),
    each on one thread (``ONE_THREAD``) with its output in its log only.

    ``on_exit(i, returncode, start)`` is called as job ``i`` exits (``start``: its ``time.time()`` at launch);
    without it a job that fails raises ``RuntimeError`` naming its log. Ctrl-C, SIGTERM or an exception (one
    ``on_exit`` raises too) stops the jobs still running before it propagates."""
    at_once = at_once or os.cpu_count() or 1
    pending = list(enumerate(jobs))
    running: dict[subprocess.Popen, tuple[int, float]] = {}
    try:
        while pending or running:
            while pending and len(running) < at_once:
                i, (cmd, log) = pending.pop(0)
                # a signal while a job starts acts once it has started, so it is stopped with the others
                with open(log, "wb") as out, interrupts_deferred():
                    proc = subprocess.Popen(
                        cmd, stdout=out, stderr=subprocess.STDOUT, env=os.environ | ONE_THREAD
                    )
                    running[proc] = (i, time.time())
            time.sleep(0.2)
            for proc in [p for p in running if p.poll() is not None]:
                i, start = running.pop(proc)
                if on_exit is not None:
                    on_exit(i, proc.returncode, start)
                elif proc.returncode != 0:
                    raise RuntimeError(
                        f"{jobs[i][0][0]} failed (exit {proc.returncode}); its output is in {jobs[i][1]}"
                    )
    except BaseException:
        for proc in running:
            proc.terminate()
        for proc in running:
            proc.wait()
        raise
