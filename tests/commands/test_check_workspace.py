"""`dlo-drake check-workspace` through its command module's run(): a reachable scenario passes,
an unreachable one fails tick by tick, and user mistakes are one-line UserErrors."""

import argparse

import pytest

from dlo_drake.commands import check_workspace
from dlo_drake.errors import UserError

# Gripper 2's clamp of this short task is 3 m from the arms' bases: no joint configuration
# reaches it, whatever the controller does.
OUT_OF_REACH = """
FAR:
  task:
    initial: {family: I, position: [3.0, 0.0]}
    desired: {family: I, position: [3.02, 0.0]}
"""


def _run(*argv: str) -> int:
    parser = argparse.ArgumentParser()
    check_workspace.add_parser(parser.add_subparsers())
    args = parser.parse_args(["check-workspace", *argv])
    return args.func(args)


def test_shipped_scenario_is_reachable_at_every_tick(capsys):
    """U1 of the shipped mass_spring.yaml, named by file name: every tick solves, exit 0."""
    assert _run("--scenarios", "mass_spring.yaml", "U1") == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.startswith("U1 "))
    ticks, failures = (int(word) for word in row.split()[1:3])
    assert ticks > 10 and failures == 0
    assert "total: " in out and ", 0 without a solution" in out


def test_unreachable_scenario_fails_every_tick(tmp_path, capsys):
    """A task 3 m away from the arms: every tick is reported without a solution, exit 1."""
    path = tmp_path / "far.yaml"
    path.write_text(OUT_OF_REACH)
    assert _run("--scenarios", str(path)) == 1
    row = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("FAR"))
    ticks, failures = (int(word) for word in row.split()[1:3])
    assert ticks >= 1 and failures == ticks
    assert f"failed ticks: {list(range(ticks))}" in row


def test_unknown_scenario_name_is_a_user_error():
    """A scenario name the file lacks is named in a UserError, before anything runs."""
    with pytest.raises(UserError, match=r"mass_spring\.yaml: no scenario X9 \(has U1, "):
        _run("X9")


def test_unknown_scenario_file_is_a_user_error(tmp_path):
    """A file that is neither a path nor a shipped file is a UserError listing the shipped."""
    with pytest.raises(UserError, match=r"no such scenario file.*shipped: .*mass_spring\.yaml"):
        _run("--scenarios", str(tmp_path / "missing.yaml"))
