from pathlib import Path

import numpy as np
import pytest

from dlo_drake.scenario import ScenarioError, load_scenario, scenario_names
from dlo_drake.task import task_shapes

MASS_SPRING = Path(__file__).parents[1] / "diagrams" / "mass_spring.yaml"


def write(tmp_path, text):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    return path


BASE = """
A:
  task:
    initial: {family: I}
    desired: {family: U, position: [0.1, 0.0]}
"""


def test_named_scenarios_of_the_shipped_file():
    """The shipped file has U1..U5, L1..L5, S1..S5, M1..M5 and OC1..OC4, all loadable."""
    names = scenario_names(MASS_SPRING)
    expected = [f"{d}{i}" for d in "ULSM" for i in range(1, 6)] + [f"OC{i}" for i in range(1, 5)]
    assert names == expected
    for name in names:
        initial, desired = task_shapes(load_scenario(MASS_SPRING, name))
        assert initial.shape == desired.shape == (10, 2)


def test_defaults_are_the_papers():
    """Defaults: DLO1, N = 10, lambda 10 mm, 0.030 m/s, 0.080 rad/s, 20 K, threshold 0.01 L."""
    scenario = load_scenario(MASS_SPRING, "U1")
    assert (scenario.dlo.length, scenario.dlo.diameter, scenario.dlo.youngs_modulus) == (
        0.7,
        0.007,
        126e6,
    )
    assert scenario.dlo.num_points == 10 and scenario.isg.step == 0.010
    assert scenario.controller.max_linear_speed == 0.030
    assert scenario.controller.max_angular_speed == 0.080
    assert scenario.controller.budget_per_shape == 20
    assert np.isclose(scenario.threshold(), 0.007)


def test_override_is_layered_over_the_scenario(tmp_path):
    """An override changes only the fields it names."""
    scenario = load_scenario(
        write(tmp_path, BASE), "A", "{isg: {step: 0.02}, dlo: {num_points: 12}}"
    )
    assert scenario.isg.step == 0.02 and scenario.dlo.num_points == 12
    assert scenario.task.desired.family == "U" and scenario.task.desired.position == [0.1, 0.0]


def test_points_override_replaces_a_family(tmp_path):
    """Giving points for a shape replaces its named family there."""
    points = np.c_[np.linspace(0, 0.7, 10), np.zeros(10)] + [0.1, 0.2]
    override = "{task: {desired: {points: %s}}}" % points.tolist()
    scenario = load_scenario(write(tmp_path, BASE), "A", override)
    _, desired = task_shapes(scenario)
    np.testing.assert_allclose(desired, points, atol=1e-12)


def test_exponent_without_a_dot_is_a_number(tmp_path):
    """youngs_modulus: 126e6 (a string to PyYAML) loads as a number."""
    text = BASE + "  dlo: {youngs_modulus: 126e6}\n"
    assert load_scenario(write(tmp_path, text), "A").dlo.youngs_modulus == 126e6


@pytest.mark.parametrize(
    "override, field",
    [
        ("{dlo: {length: thick}}", "dlo.length"),
        ("{dlo: {lenght: 0.7}}", "lenght"),
        ("{dlo: {num_points: 4}}", "dlo.num_points"),
        ("{dlo: {num_points: 10.5}}", "dlo.num_points"),
        ("{dlo: {length: -0.7}}", "dlo.length"),
        ("{dlo: {diameter: .nan}}", "dlo.diameter"),
        ("{dlo: {youngs_modulus: .inf}}", "dlo.youngs_modulus"),
        ("{isg: {step: 0}}", "isg.step"),
        ("{isg: {method: spline}}", "isg.method"),
        ("{controller: {period: 0}}", "controller.period"),
        ("{controller: {cost: sum_of_norms, solver: osqp}}", "controller.solver"),
        ("{controller: {broyden_rate: 2}}", "controller.broyden_rate"),
        ("{controller: {max_separation: 1.5}}", "controller.max_separation"),
        ("{controller: {max_separation: -0.1}}", "controller.max_separation"),
        ("{controller: {max_linear_speed: [1, 2]}}", "controller.max_linear_speed"),
        ("{task: {desired: {family: Z}}}", "task.desired.family"),
        ("{task: {initial: {position: [1]}}}", "task.initial.position"),
        ("{task: {initial: {mirror: maybe}}}", "task.initial.mirror"),
    ],
)
def test_override_mistakes_name_the_field(tmp_path, override, field):
    """A wrong value or an unknown field in an override raises ScenarioError naming it."""
    with pytest.raises(ScenarioError, match=field):
        task_shapes(load_scenario(write(tmp_path, BASE), "A", override))


@pytest.mark.parametrize(
    "extra, field",
    [
        ("  dlo: {length: thick}", "dlo.length"),
        ("  dlo: {lenght: 0.7}", "lenght"),
        ("  plant: {solver: newton}", "plant.solver"),
    ],
)
def test_file_mistakes_name_the_field_and_the_file(tmp_path, extra, field):
    """A wrong value or an unknown field in the file names the field and the file."""
    path = write(tmp_path, BASE + extra + "\n")
    with pytest.raises(ScenarioError, match=field) as error:
        load_scenario(path, "A")
    assert str(path) in str(error.value) and "scenario A" in str(error.value)


@pytest.mark.parametrize(
    "points, message",
    [
        ("[[0, 0], [0.1, 0]]", "expected 10 points"),
        (
            "[[0, 0], [1, 0], [2, 0], [3, 0], [4, 0], [5, 0], [6, 0], [7, 0], [8, 0], [9, 0]]",
            "segment",
        ),
        ("[[0, 0, 0]]", "task.desired.points"),
    ],
)
def test_bad_point_lists_name_the_field(tmp_path, points, message):
    """A point list of the wrong size or with unequal segments names task.desired.points."""
    path = write(tmp_path, BASE)
    with pytest.raises(ScenarioError, match="task.desired") as error:
        task_shapes(load_scenario(path, "A", "{task: {desired: {points: %s}}}" % points))
    assert message in str(error.value)


def test_self_intersecting_shape_is_rejected(tmp_path):
    """A desired shape that crosses itself is refused."""
    ls = 0.7 / 9
    square = [[0, 0], [ls, 0], [ls, ls], [0, ls], [0, 0.0001]]  # closes on itself
    path = write(tmp_path, BASE + "  dlo: {num_points: 5, length: %r}\n" % (4 * ls))
    with pytest.raises(ScenarioError, match="crosses itself"):
        task_shapes(load_scenario(path, "A", "{task: {desired: {points: %s}}}" % square))


def test_file_mistakes(tmp_path):
    """A missing file, bad YAML, a wrong layout and an unknown scenario name are explained."""
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario(tmp_path / "missing.yaml", "A")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(write(tmp_path, "A: [unclosed"), "A")
    with pytest.raises(ScenarioError, match="must map scenario names"):
        load_scenario(write(tmp_path, "- 1\n- 2\n"), "A")
    with pytest.raises(ScenarioError, match="no scenario 'B'"):
        load_scenario(write(tmp_path, BASE), "B")
    with pytest.raises(ScenarioError, match="--override"):
        load_scenario(write(tmp_path, BASE), "A", "[1, 2")


def test_plant_is_a_tagged_union(tmp_path):
    """`plant: !IiwaSim {...}` selects the arms, an untagged or !MassSpring plant the
    mass-spring model, and an unknown tag or field is named."""
    from dlo_drake.scenario import IiwaSim, MassSpring

    path = write(tmp_path, BASE)
    assert isinstance(load_scenario(path, "A").plant, MassSpring)
    assert isinstance(load_scenario(path, "A", "{plant: !MassSpring {}}").plant, MassSpring)
    arms = load_scenario(path, "A", "{plant: !IiwaSim {time_step: 0.002}}").plant
    assert isinstance(arms, IiwaSim) and arms.time_step == 0.002
    with pytest.raises(ScenarioError, match="unknown type tag !Robot"):
        load_scenario(path, "A", "{plant: !Robot {}}")
    with pytest.raises(ScenarioError, match="plant.time_stp"):
        load_scenario(path, "A", "{plant: !IiwaSim {time_stp: 0.002}}")


def test_a_moved_field_names_its_new_place(tmp_path):
    """An old field gets an error saying where it moved, not just that it is unknown."""
    path = write(tmp_path, BASE)
    with pytest.raises(
        ScenarioError, match="plant.realtime_rate: moved to simulator_config.target_realtime_rate"
    ):
        load_scenario(path, "A", "{plant: !IiwaSim {realtime_rate: 1.0}}")
    with pytest.raises(ScenarioError, match="plant.realtime_rate: moved.*--realtime-rate"):
        load_scenario(path, "A", "{plant: !IiwaLcm {realtime_rate: 1.0}}")


def test_simulator_config_is_drakes(tmp_path):
    """simulator_config is Drake's SimulatorConfig with its defaults; its fields are checked
    by name, and real arms accept only real time."""
    from pydrake.systems.analysis import SimulatorConfig

    path = write(tmp_path, BASE)
    default = load_scenario(path, "A").simulator_config
    assert repr(default) == repr(SimulatorConfig())
    paced = load_scenario(path, "A", "{simulator_config: {target_realtime_rate: 2.0}}")
    assert paced.simulator_config.target_realtime_rate == 2.0
    with pytest.raises(ScenarioError, match="simulator_config.target_realtime_rat: unknown"):
        load_scenario(path, "A", "{simulator_config: {target_realtime_rat: 2.0}}")
    with pytest.raises(ScenarioError, match="simulator_config.target_realtime_rate: expected"):
        load_scenario(path, "A", "{simulator_config: {target_realtime_rate: -1.0}}")
    with pytest.raises(ScenarioError, match="simulator_config.integration_scheme"):
        load_scenario(path, "A", "{simulator_config: {integration_scheme: euler}}")
    with pytest.raises(ScenarioError, match="real arms run at real time"):
        load_scenario(
            path, "A", "{plant: !IiwaLcm {}, simulator_config: {target_realtime_rate: 2.0}}"
        )


def test_arms_share_one_config():
    """IiwaSim and IiwaLcm share the arms' fields, defaults and checks (ArmsConfig)."""
    import dataclasses

    from dlo_drake.scenario import ArmsConfig, IiwaLcm, IiwaSim

    shared = {f.name: f.default for f in dataclasses.fields(ArmsConfig)}
    for kind in (IiwaSim, IiwaLcm):
        fields = {f.name: f.default for f in dataclasses.fields(kind)}
        assert {name: fields[name] for name in shared} == shared
        assert kind(clamp_height=-1.0).problem("plant").startswith("plant.clamp_height")


def test_lcm_buses_are_drakes_and_the_arms_name_theirs(tmp_path):
    """lcm_buses maps names to Drake's DrakeLcmParams; !IiwaLcm names its bus (default
    "default"), an unknown bus or a bad URL is named, and the old plant.lcm_url says where it
    moved."""
    path = write(tmp_path, BASE)
    scenario = load_scenario(path, "A", "{plant: !IiwaLcm {}}")
    assert scenario.plant_lcm_bus().lcm_url == "udpm://239.255.76.67:7667?ttl=0"
    robots = load_scenario(
        path, "A", "{lcm_buses: {robots: {lcm_url: 'memq://'}}, plant: !IiwaLcm {lcm_bus: robots}}"
    )
    assert robots.plant_lcm_bus().lcm_url == "memq://"
    assert set(robots.lcm_buses) == {"default", "robots"}
    with pytest.raises(ScenarioError, match="plant.lcm_bus: expected one of lcm_buses"):
        load_scenario(path, "A", "{plant: !IiwaLcm {lcm_bus: robots}}")
    with pytest.raises(ScenarioError, match="lcm_buses.default.lcm_url: expected an LCM URL"):
        load_scenario(path, "A", "{lcm_buses: {default: {lcm_url: 'http://x'}}}")
    with pytest.raises(ScenarioError, match="plant.lcm_url: moved to lcm_buses"):
        load_scenario(path, "A", "{plant: !IiwaLcm {lcm_url: 'memq://'}}")
