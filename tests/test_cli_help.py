"""``--help`` renders for every console script we ship and for LeRobot's with FLAP chosen.

argparse %-formats each field's help text (draccus takes it from the field's comment), so a stray "70%"
in a comment crashes ``--help`` with a TypeError or ValueError. The scripts' own ``main`` runs in-process
with LeRobot's parser wrapper, exactly as the console script calls it.
"""

import sys
from importlib.metadata import entry_points

import pytest

import lerobot_flap  # noqa: F401  (registers "flap" and the envs)

OURS = sorted(
    (ep.name, ep.value) for ep in entry_points(group="console_scripts") if ep.name.startswith("lerobot-flap-")
)
LEROBOTS = [
    ("lerobot-train", "lerobot.scripts.lerobot_train:main", "--policy.iql.awr_beta"),
    ("lerobot-eval", "lerobot.scripts.lerobot_eval:main", "--env.camera"),
]


def _help(monkeypatch, capsys, name: str, target: str, *args: str) -> str:
    module, func = target.split(":")
    main = getattr(__import__(module, fromlist=[func]), func)
    monkeypatch.setattr(sys, "argv", [name, *args, "--help"])
    with pytest.raises(SystemExit) as exit_info:
        main()
    assert exit_info.value.code in (0, None)
    return capsys.readouterr().out


def test_every_console_script_of_ours_is_checked():
    shipped = {"lerobot-flap-collect", "lerobot-flap-finetune", "lerobot-flap-reproduce"}
    assert shipped <= {name for name, _ in OURS}  # the installed entry points, not an empty list


@pytest.mark.parametrize("name, target", OURS, ids=[name for name, _ in OURS])
def test_our_help_renders(monkeypatch, capsys, name, target):
    assert "usage:" in _help(monkeypatch, capsys, name, target)


@pytest.mark.parametrize("name, target, flag", LEROBOTS, ids=[name for name, _, _ in LEROBOTS])
def test_lerobots_help_renders_flaps_fields(monkeypatch, capsys, name, target, flag):
    out = _help(monkeypatch, capsys, name, target, "--policy.type=flap", "--env.type=flap_metaworld")
    assert flag in out
