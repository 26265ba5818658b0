"""``--help`` renders for every console script we ship and for LeRobot's with FLAP chosen.

argparse %-formats each field's help text (draccus takes it from the field's comment), so a stray "70%"
in a comment crashes ``--help`` with a TypeError or ValueError. Each script's installed entry point runs
in-process, through LeRobot's parser wrapper, exactly as the console script calls it.
"""

import sys
from importlib.metadata import entry_points

import pytest

import lerobot_flap  # noqa: F401  (registers "flap" and the envs)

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
