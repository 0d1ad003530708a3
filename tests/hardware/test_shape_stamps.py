"""The shape channel's capture stamps: the age check, and a used message's stamp on the
receiving diagram's clock (`LcmMessageInput` output ``sent_at``)."""

import time
from pathlib import Path

import numpy as np
import pytest
from drake import lcmt_scope
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator

from dlo_drake.diagram.builder import build_diagram
from dlo_drake.hardware.lcm_io import LcmMessageInput, dlo_points_problem, encode_dlo_points
from dlo_drake.hardware.shape_stamps import CLOCK_TOLERANCE_S, capture_age_problem
from dlo_drake.scenario import load_scenario
from dlo_drake.task import task_shapes

LCM_FILE = Path(__file__).parents[2] / "diagrams" / "iiwa_lcm.yaml"

NOW = 1.8e9  # s since the epoch
MEMQ_BUS = "{default: {lcm_url: 'memq://'}}"  # No network for a diagram that is only built.


def test_a_shape_older_than_the_timeout_or_from_the_future_is_refused():
    """Ages 0 to max_age (and up to the clock tolerance ahead) pass; older is "stale", further
    ahead "captured in the future", each naming the age."""
    utime = round(NOW * 1e6)
    for age in (0.0, 0.499, -0.9 * CLOCK_TOLERANCE_S):
        assert capture_age_problem(utime, 0.5, NOW + age) is None
    stale = capture_age_problem(utime, 0.5, NOW + 0.75)
    assert stale.kind == "stale" and "0.75 s ago" in stale.detail and "0.5 s" in stale.detail
    future = capture_age_problem(utime, 0.5, NOW - 0.2)
    assert future.kind == "captured in the future" and "0.20 s ahead" in future.detail


def test_sent_at_is_the_stamp_on_the_diagram_clock():
    """A shape captured 0.2 s before it is used at diagram time 3.0 has sent_at 2.8 (within
    the time the poll takes); NaN before any."""
    system = LcmMessageInput(
        "memq://shape_stamps_test",
        "DLO_POINTS",
        lcmt_scope,
        lambda message: dlo_points_problem(message, 2),
        0.005,
        clock_slack=0.25,
    )
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    assert np.isnan(system.GetOutputPort("sent_at").Eval(context)[0])
    context.SetTime(3.0)
    bus: DrakeLcm = system._lcm  # memq is per DrakeLcm instance: publish on the system's own.
    bus.Publish("DLO_POINTS", encode_dlo_points(np.zeros(4), round((time.time() - 0.2) * 1e6)))
    simulator.AdvanceTo(3.001)
    sent_at = system.GetOutputPort("sent_at").Eval(context)[0]
    assert 2.8 - 0.05 <= sent_at <= 2.8


@pytest.mark.parametrize("stamps, timed", [("capture", True), ("arrival", False)])
def test_capture_stamps_give_the_controller_the_shape_time(stamps, timed):
    """On the real arms with capture stamps (the default) the shape's time reaches the
    controller, which then predicts the shape now; with arrival stamps it does not."""
    override = f"{{plant: !IiwaLcm {{shape_stamps: {stamps}}}, lcm_buses: {MEMQ_BUS}}}"
    scenario = load_scenario(LCM_FILE, "U1", override)
    initial, desired = task_shapes(scenario)
    loop = build_diagram(scenario, initial, desired)
    assert loop.controller.HasInputPort("shape_time") == timed
    assert (loop.shape_source.shape_time is not None) == timed
