"""FLAP's errors: each one line that names what is wrong and the fix, and the exit status it means.

``UsageError`` is a bad value of a config field or flag, found before any work starts. It derives from
draccus's ``DecodingError`` on purpose: draccus re-words a ``ValueError`` raised while building a config into
"Couldn't instantiate class ..." and drops its message, but passes a ``DecodingError`` on, and LeRobot's
``parser.wrap`` prints it as one ``error:`` line. So ``lerobot-train --policy.type=flap
--policy.image_size=50``
ends with FLAP's own message (exit status 1, LeRobot's for every bad flag). ``RunFailed`` is a run that could
not produce what it was asked for.

Our own commands are declared with :func:`entrypoint`: exit status 2 for a bad flag (as shells expect of a
usage error), 1 for a failed run, 130 / 143 for Ctrl-C / SIGTERM after the run saved what it had.
"""

from __future__ import annotations

import functools
import json
import logging
import re
import sys
from pathlib import Path

from draccus.utils import DecodingError
from lerobot.configs import parser

from .utils import interrupt_exit_status, sigterm_as_interrupt

USAGE, FAILURE = 2, 1


class FLAPError(Exception):
    """An error FLAP explains in one line; ``exit_status`` is what a command exits with on it."""

    exit_status = FAILURE


class UsageError(FLAPError, DecodingError):
    """A bad value of a field or flag: names the field, the value, what is allowed and the fix."""

    exit_status = USAGE

    def __init__(self, message: str):
        DecodingError.__init__(self, (), message)

    def __reduce__(self):  # picklable across worker processes despite DecodingError's two-argument init
        return type(self), (self.message,)


def check_checkpoint_path(path: str | None, flag: str = "policy.path") -> None:
    """A local checkpoint folder must hold a config.json; anything else must look like a hub id
    (owner/name)."""
    check(path is not None, flag, None, "required: a FLAP checkpoint's pretrained_model folder or a hub id")
    local = Path(path)
    if local.exists():
        check(
            (local / "config.json").exists(),
            flag,
            path,
            "holds no config.json: pass a checkpoint's "
            "pretrained_model folder, e.g. outputs/train/RUN/checkpoints/last/pretrained_model",
        )
    else:
        check(
            re.fullmatch(r"[\w.-]+/[\w.-]+", str(path)) is not None,
            flag,
            path,
            "no such folder, and not a hub id (owner/name); check the path",
        )


def check_flap_checkpoint(path: str | None, command: str, flag: str = "policy.path") -> None:
    """``path`` is a FLAP checkpoint (a folder, or a hub id whose config is fetched): otherwise a UsageError
    naming the policy type it holds and the ``command`` that needs FLAP."""
    check_checkpoint_path(path, flag)
    config_file = Path(path) / "config.json"
    if config_file.exists():
        kind = json.loads(config_file.read_text()).get("type")
    else:
        from lerobot.configs.policies import PreTrainedConfig

        kind = PreTrainedConfig.from_pretrained(path).type
    check(kind == "flap", flag, path, f"holds a {kind!r} policy; {command} needs FLAP")


def check_dataset_root(root, flag: str = "dataset.root") -> None:
    """A local dataset folder (when given) must hold a LeRobotDataset."""
    if root is not None:
        check(
            (Path(root) / "meta" / "info.json").exists(),
            flag,
            root,
            "holds no LeRobotDataset (no meta/info.json); pass the folder a dataset was written to",
        )


def check_dataset_output(root: Path, resume: bool) -> None:
    """A run that writes a dataset at ``--root``: resuming needs the dataset there; a new run needs the folder
    absent or empty."""
    has_dataset = (root / "meta" / "info.json").exists()
    if resume:
        check(
            has_dataset,
            "resume",
            "true",
            f"there is no dataset at --root={root} to resume; drop --resume to start it",
        )
    else:
        check(
            not has_dataset,
            "root",
            root,
            "holds a dataset; pass --resume=true to continue it, or choose a new --root",
        )
        check(
            not root.exists() or not any(root.iterdir()),
            "root",
            root,
            "exists and is not empty (and holds no dataset); choose a new --root",
        )


def check_episodes(episodes: list[int] | int, total: int, flag: str) -> None:
    bad = [e for e in ([episodes] if isinstance(episodes, int) else episodes) if not 0 <= e < total]
    check(
        not bad,
        flag,
        episodes,
        f"episode(s) {bad} out of range: the dataset has {total} episodes (0..{total - 1})",
    )


def check_same_plan(saved: dict, now: dict, run: str, elsewhere: str) -> None:
    """Refuse to resume ``run`` (e.g. "the run in DIR") when a field of its saved plan differs from the
    command's, naming the field; ``elsewhere`` is the other way out (e.g. "pick a new --output_dir")."""
    for name in sorted(set(saved) | set(now)):
        check(
            saved.get(name) == now.get(name),
            name,
            now.get(name),
            f"{run} was started with {saved.get(name)}; resume with the same value (or {elsewhere})",
        )


class RunFailed(FLAPError):
    """A run that could not produce what it was asked for (nothing collected, every input broken, ...)."""


def check(ok: bool, flag: str, value, allowed: str) -> None:
    """Raise ``UsageError("--flag=value: allowed")`` unless ``ok``; ``allowed`` says what is valid (and the
    fix)."""
    if not ok:
        shown = f"[{','.join(map(str, value))}]" if isinstance(value, (list, tuple)) else value  # as typed
        raise UsageError(f"--{flag}={shown}: {allowed}")


def install_excepthook() -> None:
    """Print a :class:`FLAPError` that reaches the top of a program as its one ``error:`` line (e.g. a bad
    ``--dataset.root`` found by FLAP inside ``lerobot-train``); every other exception keeps its traceback."""
    previous = sys.excepthook
    if getattr(previous, "_flap", False):
        return

    def hook(kind, value, traceback):
        if isinstance(value, FLAPError):
            print(f"error: {value}", file=sys.stderr, flush=True)
        else:
            previous(kind, value, traceback)

    hook._flap = True
    sys.excepthook = hook


def entrypoint(resume_hint: str | None = None):
    """Declare a ``lerobot-flap-*`` main taking its draccus config (in place of LeRobot's ``parser.wrap()``,
    which it uses). A :class:`FLAPError` becomes one ``error:`` line and its exit status; a bad flag caught by
    LeRobot's parser exits 2 (it exits 1); Ctrl-C and SIGTERM exit 130 and 143 once the run has saved what it
    had, logging ``resume_hint`` (how to continue)."""

    def wrap(main):
        started = False

        @functools.wraps(main)
        def body(cfg, *args, **kwargs):
            nonlocal started
            started = True
            return main(cfg, *args, **kwargs)

        parsed = parser.wrap()(body)

        @functools.wraps(main)
        def run(*args, **kwargs):
            try:
                with sigterm_as_interrupt():
                    return parsed(*args, **kwargs)
            except FLAPError as error:
                print(f"error: {error}", file=sys.stderr, flush=True)
                sys.exit(error.exit_status)
            except KeyboardInterrupt as interrupt:
                if resume_hint:
                    logging.warning(f"Interrupted; {resume_hint}")
                sys.exit(interrupt_exit_status(interrupt))
            except SystemExit as exit_:
                if not started and exit_.code == 1:  # LeRobot's parser.wrap on a bad flag
                    sys.exit(USAGE)
                raise

        return run

    return wrap
