"""The simulators behind the ``flap_metaworld`` env: each suite names its tasks and builds the MuJoCo env and
the scripted expert for one. A new suite is one module defining a ``Suite``, plus its line in ``SUITES``."""

from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Suite:
    """name: shown in errors. tasks: () -> the task names it runs (imported lazily: MuJoCo is heavy).
    make: (task, camera, image_size, layout) -> (env, expert): a MetaWorld-style env (``reset``, ``step`` with
    ``info["success"]``, ``render``) and an expert with ``get_action(obs)`` (and ``reset()`` if stateful).
    takes_layout: whether ``--env.layout`` (the tabletop's randomization ranges) applies."""

    name: str
    tasks: Callable[[], list[str]]
    make: Callable
    takes_layout: bool = False


def suites() -> tuple[Suite, ...]:
    from . import metaworld_suite, tabletop

    return (tabletop.SUITE, metaworld_suite.SUITE)


def suite_of(task: str) -> Suite | None:
    """The suite that runs ``task``, or None."""
    return next((s for s in suites() if task in s.tasks()), None)
