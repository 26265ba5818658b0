"""``--help`` renders for every console script we ship and for LeRobot's with FLAP chosen, and says what
each of our flags does.

argparse %-formats each field's help text (draccus takes it from the field's comment), so a stray "70%"
in a comment crashes ``--help`` with a TypeError or ValueError. Each script's installed entry point runs
in-process, through LeRobot's parser wrapper, exactly as the console script calls it.
"""

import dataclasses
import sys
from importlib.metadata import entry_points

import pytest
from draccus.wrappers.docstring import get_attribute_docstring, get_preferred_help_text

import lerobot_flap  # noqa: F401  (registers "flap" and the envs)
from lerobot_flap.bridge.config import ConvertBridgeConfig
from lerobot_flap.collect import CollectConfig
from lerobot_flap.configuration_flap import FLAPConfig
from lerobot_flap.envs.configs import FLAPMetaWorldEnvConfig
from lerobot_flap.inspection.diagnostics import DiagnoseConfig
from lerobot_flap.inspection.plans import PlanConfig
from lerobot_flap.online.config import FinetuneConfig
from lerobot_flap.reproduce import ReproduceConfig
from lerobot_flap.scripts.plot_finetune import PlotConfig

SCRIPTS = entry_points(group="console_scripts")
OURS = sorted(name for name in SCRIPTS.names if name.startswith("lerobot-flap-"))
LEROBOTS = [("lerobot-train", "--policy.iql.awr_beta"), ("lerobot-eval", "--env.camera")]


def _help(monkeypatch, capsys, name: str, *args: str) -> str:
    monkeypatch.setattr(sys, "argv", [name, *args, "--help"])
    with pytest.raises(SystemExit) as exit_info:
        SCRIPTS[name].load()()
    assert exit_info.value.code in (0, None)
    return capsys.readouterr().out


def test_every_console_script_of_ours_is_checked():
    shipped = {"lerobot-flap-collect", "lerobot-flap-finetune", "lerobot-flap-reproduce"}
    assert shipped <= set(OURS)  # the installed entry points, not an empty list


@pytest.mark.parametrize("name", OURS)
def test_our_help_renders(monkeypatch, capsys, name):
    assert "usage:" in _help(monkeypatch, capsys, name)


@pytest.mark.parametrize("name, flag", LEROBOTS, ids=[name for name, _ in LEROBOTS])
def test_lerobots_help_renders_flaps_fields(monkeypatch, capsys, name, flag):
    out = _help(monkeypatch, capsys, name, "--policy.type=flap", "--env.type=flap_metaworld")
    assert flag in out


def _our_flags(config_class, prefix=""):
    """(flag, the help draccus gives it) for each field our own dataclasses declare, groups walked into."""
    for f in dataclasses.fields(config_class):
        if f.name not in config_class.__dict__.get("__annotations__", {}):
            continue  # inherited from LeRobot's base class, its help is LeRobot's
        default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
        if dataclasses.is_dataclass(default):  # a group (--policy.planner.*): its fields are the flags
            if type(default).__module__.startswith("lerobot_flap"):
                yield from _our_flags(type(default), f"{prefix}{f.name}.")
            continue
        doc = get_attribute_docstring(config_class, f.name)
        yield f"--{prefix}{f.name}", (get_preferred_help_text(doc) or "").strip()


CONFIGS = [
    (FLAPConfig, "policy."),
    (FLAPMetaWorldEnvConfig, "env."),
    (CollectConfig, ""),
    (FinetuneConfig, ""),
    (ReproduceConfig, ""),
    (ConvertBridgeConfig, ""),
    (PlanConfig, ""),
    (DiagnoseConfig, ""),
    (PlotConfig, ""),
]


@pytest.mark.parametrize("config_class, prefix", CONFIGS, ids=[c.__name__ for c, _ in CONFIGS])
def test_each_of_our_flags_says_what_it_does(config_class, prefix):
    flags = dict(_our_flags(config_class, prefix))
    assert len(flags) >= 2
    assert [flag for flag, text in flags.items() if not text] == []


def test_a_flags_comment_is_its_help_line(monkeypatch, capsys):
    out = " ".join(_help(monkeypatch, capsys, "lerobot-flap-collect").split())
    assert "--episodes_per_pair int episodes per (task, camera) pair (default: 20)" in out
    out = " ".join(_help(monkeypatch, capsys, "lerobot-train", "--policy.type=flap").split())
    assert "--policy.planner.num_subgoals int K; the last planned subgoal" in out
