"""Small helpers shared by the long-running entry points."""

from __future__ import annotations

import contextlib
import signal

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
