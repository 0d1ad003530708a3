"""The physical cable carried by the two simulated arms (`!IiwaSim {dlo: multibody}`)."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from dlo_drake.dlo import DLO1
from dlo_drake.plants.arms_cable import health_problem
from dlo_drake.plants.configs import IiwaSim
from dlo_drake.plants.iiwa_station import FRONT_CAMERA, IiwaStation, add_arms_and_dlo
from dlo_drake.plants.mass_spring import EquilibriumError
from dlo_drake.plants.multibody_cable_chain import cylinder_mass
from dlo_drake.plants.multibody_cable_config import MultibodyCable
from dlo_drake.scenario import ScenarioError, load_scenario


def _arc(params, bend: float) -> np.ndarray:
    """A shape whose segments turn evenly from -bend to bend (rad), l_s apart, from (0, 0)."""
    theta = np.linspace(-bend, bend, params.num_points - 1)
    steps = params.segment_length * np.column_stack([np.cos(theta), np.sin(theta)])
    return np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])


ARC = _arc(DLO1, 0.4)


def test_bad_arms_dlo_fields_name_the_field():
    assert IiwaSim().problem("plant") is None
    assert IiwaSim(dlo="multibody").problem("plant") is None
    assert "plant.dlo: expected mass_spring or multibody" in IiwaSim(dlo="rope").problem("plant")
    problem = IiwaSim(dlo="multibody", cable=MultibodyCable(friction=-1.0)).problem("plant")
    assert problem.startswith("plant.cable.friction: expected")


@pytest.fixture(scope="module")
def held():
    """The station on the arc, held still (zero command) for 0.3 s."""
    station = IiwaStation(IiwaSim(dlo="multibody"), DLO1, ARC)
    builder = DiagramBuilder()
    system = builder.AddSystem(station.diagram)
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(6)))
    builder.Connect(zero.get_output_port(), system.GetInputPort("gripper_velocity_command"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = system.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    station.set_initial_state(context)
    simulator.AdvanceTo(0.3)
    return station, system, context


def test_the_settled_cable_is_near_the_requested_shape(held):
    """Laid along the arc and settled between the arms' clamps 0.05 m above the table, the
    cable's feature points lie within a few mm of the arc's (it sags onto the table)."""
    station, _, _ = held
    error = np.linalg.norm(station.settled_initial_points - ARC, axis=1)
    assert np.max(error) < 4e-3
    assert np.max(error) > 1e-5  # gravity moved it: the points are the chain's, not the request


def test_the_chain_is_welded_to_the_tools_and_stays_near_its_settled_shape(held):
    """Held still, the cable's ends stay at the tools' clamp points, the cable stays within a few
    mm of the shape it settled to (the arms take up its load, the 1 ms step its contact), its
    links stay above the table top and, 0.05 m up between clamps 0.68 m apart, it sags under
    its weight below the clamps' height (its bending stiffness holds it off the table here)."""
    station, system, context = held
    points = system.GetOutputPort("dlo_points").Eval(context).reshape(-1, 2)
    poses = system.GetOutputPort("gripper_poses").Eval(context)
    np.testing.assert_allclose(points[[0, -1]], poses[[0, 1, 3, 4]].reshape(2, 2), atol=5e-4)
    np.testing.assert_allclose(points, station.settled_initial_points, atol=5e-3)
    dlo = station.diagram.GetSubsystemByName("dlo")
    vertices = dlo.GetOutputPort("vertices").Eval(station.diagram.GetSubsystemContext(dlo, context))
    heights = vertices.reshape(-1, 3)[:, 2]
    assert np.min(heights) > 0.0
    assert np.min(heights) < IiwaSim().clamp_height - 0.01
    np.testing.assert_allclose(heights[[0, -1]], IiwaSim().clamp_height, atol=2e-3)


def test_the_clamps_carry_the_hanging_cables_weight(held):
    """The cable's wrenches on the clamps (from the joint reactions) pull down by the weight of
    its free links, which hang between the clamps (the clamped links are the tools'), and
    each clamp carries part of it."""
    station, _, context = held
    loads = station.diagram.GetSubsystemByName("cable_clamp_loads")
    wrenches = loads.get_output_port().Eval(station.diagram.GetSubsystemContext(loads, context))
    wrenches = wrenches.reshape(2, 6)
    k = MultibodyCable().links_per_segment
    free = DLO1.length * (1.0 - 2.0 / (k * (DLO1.num_points - 1)))
    weight = 9.81 * cylinder_mass(DLO1.diameter, free, MultibodyCable().density)
    np.testing.assert_allclose(-np.sum(wrenches[:, 5]), weight, rtol=0.05)
    assert np.all(wrenches[:, 5] < 0.0)


def test_a_cable_off_its_tool_fails_the_plant():
    """A chain whose end left tool 2 (its first joint turned by 0.5 rad) is not physical: its
    points raise EquilibriumError naming the gap, the run's plant_failed."""
    builder = DiagramBuilder()
    parts = add_arms_and_dlo(builder, IiwaSim(dlo="multibody"), DLO1, ARC)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = parts.plant.GetMyMutableContextFromRoot(context)
    yaw0 = parts.plant.GetJointByName("yaw0")
    yaw0.set_angle(plant_context, yaw0.get_angle(plant_context) + 0.5)
    with pytest.raises(EquilibriumError, match="off its tool, more than max_stretch"):
        parts.dlo_points.Eval(parts.dlo_points.get_system().GetMyContextFromRoot(context))


def test_health_problem():
    """Finite, welded and above the table is healthy; each violation is named."""
    vertices = np.array([[0.0, 0.0, 0.05], [0.3, 0.0, 0.01], [0.6, 0.0, 0.05]])
    config = MultibodyCable()
    assert health_problem(vertices, vertices[-1], DLO1, config) == ""
    off = vertices[-1] + [0.0, 0.02, 0.0]  # 20 mm > 0.02 L = 14 mm
    assert "20.0 mm off its tool" in health_problem(vertices, off, DLO1, config)
    low = vertices.copy()
    low[1, 2] = -0.004  # below -d / 2
    assert "fell through the table" in health_problem(low, low[-1], DLO1, config)
    bad = vertices.copy()
    bad[1, 0] = np.nan
    assert "not finite" in health_problem(bad, bad[-1], DLO1, config)


def test_the_camera_sees_the_chains_own_capsules():
    """With a camera the station renders the chain's capsules (no mass-spring tube): the pixels
    where the hanging cable's link ends project, at their own heights, are dark."""
    station = IiwaStation(IiwaSim(dlo="multibody"), DLO1, ARC, camera=FRONT_CAMERA)
    names = [system.get_name() for system in station.diagram.GetSystems()]
    assert "dlo_geometry" not in names
    context = station.diagram.CreateDefaultContext()
    station.set_initial_state(context)
    image = station.diagram.GetOutputPort("color_image").Eval(context)
    rgb = np.asarray(image.data)[:, :, :3].astype(float)
    dlo = station.diagram.GetSubsystemByName("dlo")
    vertices = dlo.GetOutputPort("vertices").Eval(station.diagram.GetSubsystemContext(dlo, context))
    vertices = vertices.reshape(-1, 3)
    inner = vertices[2:-2]  # the free links, away from the jaws
    for x, y, z in inner:
        u, v = np.round(FRONT_CAMERA.calibration(z).to_pixels(np.array([[x, y]]))[0]).astype(int)
        assert np.mean(rgb[v, u]) < 80, (x, y, z, rgb[v, u])
    # The mass-spring tube would lie in the clamps' plane: above the sagging middle's pixels.
    x, y, z = inner[len(inner) // 2]
    u, v = np.round(
        FRONT_CAMERA.calibration(IiwaSim().clamp_height).to_pixels(np.array([[x, y]]))[0]
    ).astype(int)
    assert np.mean(rgb[v, u]) > 120


def test_scenario_errors_name_the_arms_cable_field():
    """A scenario's bad `dlo` or `cable` field is a ScenarioError naming it."""
    with pytest.raises(ScenarioError, match=r"plant\.dlo: expected mass_spring or multibody"):
        load_scenario("diagrams/iiwa_sim.yaml", "U1", "{plant: !IiwaSim {dlo: rope}}")
    with pytest.raises(ScenarioError, match=r"plant\.cable\.links_per_segment: expected"):
        load_scenario(
            "diagrams/iiwa_lcm.yaml",
            "U1",
            "{plant: !IiwaLcm {dlo: multibody, cable: {links_per_segment: 0}}}",
        )
    scenario = load_scenario(
        "diagrams/iiwa_sim.yaml", "U1", "{plant: !IiwaSim {dlo: multibody, cable: {friction: 0.5}}}"
    )
    assert scenario.plant.cable.friction == 0.5
