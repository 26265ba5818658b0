"""``run_side_by_side``: the runner of ``make demo``'s and ``lerobot-flap-reproduce``'s evaluations."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from lerobot_flap.utils import run_side_by_side


def _python(code: str) -> list[str]:
    return [sys.executable, "-c", code]


def _wait_for(path: Path, then: str = "sys.exit(0)") -> list[str]:
    """A command that waits (up to 60 s) for ``path``, then runs ``then`` (exit 1 if it never comes)."""
    return _python(
        "import pathlib, sys, time\n"
        f"p = pathlib.Path({str(path)!r})\n"
        "for _ in range(600):\n"
        f"    if p.exists(): {then}\n"
        "    time.sleep(0.1)\n"
        "sys.exit(1)\n"
    )


def test_jobs_run_at_once_on_one_thread_each(tmp_path):
    marker = tmp_path / "b_started"
    jobs = [
        (_wait_for(marker), tmp_path / "a.log"),  # finishes only once b is running
        (
            _python(
                f"import os, pathlib; pathlib.Path({str(marker)!r}).touch(); "
                "print(os.environ['OMP_NUM_THREADS'])"
            ),
            tmp_path / "b.log",
        ),
    ]
    exits = []
    run_side_by_side(jobs, at_once=2, on_exit=lambda i, code, start: exits.append((i, code)))
    assert sorted(exits) == [(0, 0), (1, 0)]
    assert (tmp_path / "b.log").read_text().strip() == "1"  # its output went to its log, on one thread


def test_at_once_one_runs_them_in_order(tmp_path):
    marker = tmp_path / "first_done"
    jobs = [
        (_python(f"import pathlib; pathlib.Path({str(marker)!r}).touch()"), tmp_path / "1.log"),
        (
            _python(f"import pathlib, sys; sys.exit(0 if pathlib.Path({str(marker)!r}).exists() else 3)"),
            tmp_path / "2.log",
        ),
    ]
    run_side_by_side(jobs, at_once=1)  # raises if the second started before the first ended


def test_a_failed_job_names_its_log_and_stops_the_others(tmp_path):
    pid_file = tmp_path / "sleeper.pid"
    sleeper = _python(
        f"import os, pathlib, time; t = pathlib.Path({str(pid_file)!r} + '.tmp'); "
        f"t.write_text(str(os.getpid())); t.rename({str(pid_file)!r}); time.sleep(600)"
    )
    failing = _wait_for(pid_file, then="print('broken input'); sys.exit(2)")  # fails once the sleeper runs
    with pytest.raises(RuntimeError, match=r"failed \(exit 2\); its output is in .*bad\.log"):
        run_side_by_side([(sleeper, tmp_path / "sleeper.log"), (failing, tmp_path / "bad.log")], at_once=2)
    assert "broken input" in (tmp_path / "bad.log").read_text()
    with pytest.raises(ProcessLookupError):  # the sleeper was stopped and reaped, not left running
        os.kill(int(pid_file.read_text()), 0)
