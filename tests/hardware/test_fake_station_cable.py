"""The fake station with the physical cable (`!IiwaLcm {dlo: multibody}`): the cable's chain
in the arms' plant, its points to the shape channel and its real pull, counted once, in the
external torques the drivers report."""

import numpy as np
from drake import lcmt_iiwa_status
from pydrake.multibody.tree import JacobianWrtVariable

from dlo_drake.hardware.fake_station import FakeStation
from dlo_drake.scenario import load_scenario
from dlo_drake.task import task_shapes


def test_the_fake_station_runs_the_physical_cable():
    scenario = load_scenario("diagrams/iiwa_lcm.yaml", "U1", "{plant: !IiwaLcm {dlo: multibody}}")
    initial, _ = task_shapes(scenario)
    station = FakeStation(
        scenario.plant,
        scenario.dlo_params(),
        initial,
        realtime_rate=0.0,
        lcm_url="memq://physical_cable",
    )
    statuses = []
    station.lcm.Subscribe(
        "IIWA_STATUS_LEFT", lambda data: statuses.append(lcmt_iiwa_status.decode(data))
    )
    station.run(0.2)
    station.lcm.HandleSubscriptions(0)
    assert statuses
    root = station.simulator.get_context()
    diagram = station.diagram
    # The shape channel's publisher gets the chain's points (the straight cable, taut).
    publisher = diagram.GetSubsystemByName("dlo_points_publisher")
    points = publisher.get_input_port().Eval(publisher.GetMyContextFromRoot(root))
    np.testing.assert_allclose(points.reshape(-1, 2), initial, atol=3e-3)
    loads = diagram.GetSubsystemByName("tool_loads")
    loads_context = loads.GetMyContextFromRoot(root)
    assert not any(
        loads.get_input_port(i).get_name() == "dlo_points" for i in range(loads.num_input_ports())
    )  # no mass-spring estimate beside the real load
    clamp_loads = diagram.GetSubsystemByName("cable_clamp_loads")
    wrenches = clamp_loads.get_output_port().Eval(clamp_loads.GetMyContextFromRoot(root))
    wrenches = wrenches.reshape(2, 6)
    assert np.all(wrenches[:, 5] < 0.0)  # the hanging cable pulls the tools down
    plant = diagram.GetSubsystemByName("plant")
    plant_context = plant.GetMyContextFromRoot(root)
    expected = []
    for side, tool in enumerate(("tool_left", "tool_right")):
        clamp = plant.GetFrameByName("clamp", plant.GetModelInstanceByName(tool))
        J = plant.CalcJacobianSpatialVelocity(
            plant_context,
            JacobianWrtVariable.kV,
            clamp,
            np.zeros(3),
            plant.world_frame(),
            plant.world_frame(),
        )
        arm = plant.GetModelInstanceByName(("iiwa_left", "iiwa_right")[side])
        expected.append(plant.GetVelocitiesFromArray(arm, J.T @ wrenches[side]))
    load_torques = loads.GetOutputPort("load_torques").Eval(loads_context)
    np.testing.assert_allclose(load_torques, np.concatenate(expected), atol=1e-9)
    assert np.max(np.abs(load_torques)) > 0.05  # N m: a cable's weight at the arm's reach
