"""The fake station's driver flags: none gives the driver's defaults, each switch turns off its
behaviour, a push and the driver's own flag formats are read, mistakes are named."""

import argparse

import pytest

from dlo_drake.errors import UserError
from dlo_drake.hardware.driver_flags import SWITCHES, add_driver_arguments, driver_options
from dlo_drake.hardware.kuka_driver_emulator import DriverBehaviour
from dlo_drake.hardware.tool_loads import ToolPush


def options(*argv):
    parser = argparse.ArgumentParser()
    add_driver_arguments(parser)
    return driver_options(parser.parse_args(list(argv)))


def test_no_flags_are_the_driver_defaults_and_each_switch_turns_one_off():
    """No flag: DriverBehaviour(), no push; --no-X sets only X's field False."""
    assert options() == (DriverBehaviour(), None)
    for flag, (field, _) in SWITCHES.items():
        behaviour, _ = options(f"--no-{flag}")
        assert getattr(behaviour, field) is False
        assert behaviour == DriverBehaviour(**{field: False})


def test_values_push_and_mistakes():
    """Numbers and the per-joint list are read, a push parsed; a bad value is named."""
    behaviour, push = options(
        "--sync-measurements", "0", "--start-command-guard", "0", "--push", "right,2,1,2,3"
    )
    assert (behaviour.sync_measurements, behaviour.start_command_guard) == (0, 0.0)
    assert push == ToolPush(1, 2.0, (1.0, 2.0, 3.0))
    behaviour, _ = options("--joint-ext-trq-limit", "1,2,3,4,5,6,7")
    assert behaviour.joint_ext_trq_limit == (1, 2, 3, 4, 5, 6, 7)
    for argv, message in (
        (("--push", "left,1,0,0"), "--push must be ARM,T,FX,FY,FZ"),
        (("--ext-trq-limit", "0"), "--ext-trq-limit must be > 0 N m"),
        (("--joint-ext-trq-limit", "1,2"), "must contain 7 comma delimited values"),
    ):
        with pytest.raises(UserError, match=message):
            options(*argv)
