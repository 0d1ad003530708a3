"""The registry of plant and shape-source types drives the scenario's tagged unions."""

import pytest

from dlo_drake import registry
from dlo_drake.scenario import ScenarioError, load_scenario

BASE = "A: {task: {initial: {family: I}, desired: {family: U, position: [0.1, 0.0]}}}\n"


def write(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(BASE)
    return path


@pytest.mark.parametrize("entry", registry.PLANT_TYPES, ids=lambda e: e.config.__name__)
def test_every_plant_type_loads_by_its_tag(tmp_path, entry):
    """`plant: !<Name> {}` gives the registered config, and its adder is importable."""
    plant = load_scenario(write(tmp_path), "A", f"{{plant: !{entry.config.__name__} {{}}}}").plant
    assert type(plant) is entry.config
    assert registry.plant_type(plant) is entry
    assert callable(registry.adder(entry))


@pytest.mark.parametrize("entry", registry.SHAPE_SOURCE_TYPES, ids=lambda e: e.config.__name__)
def test_every_shape_source_type_loads_by_its_tag(tmp_path, entry):
    """`shape_source: !<Name> {}` gives the registered config, and its adder is importable."""
    source = load_scenario(
        write(tmp_path), "A", f"{{shape_source: !{entry.config.__name__} {{}}}}"
    ).shape_source
    assert type(source) is entry.config
    assert registry.shape_source_type(source) is entry
    assert callable(registry.adder(entry))


def test_the_first_entries_are_the_defaults(tmp_path):
    """A scenario without plant or shape_source gets the first registered of each."""
    scenario = load_scenario(write(tmp_path), "A")
    assert type(scenario.plant) is registry.PLANT_TYPES[0].config
    assert type(scenario.shape_source) is registry.SHAPE_SOURCE_TYPES[0].config


def test_an_unregistered_config_is_refused():
    """Looking up a type that is not registered names the known ones."""
    with pytest.raises(TypeError, match="not a registered plant type .known: MassSpring"):
        registry.plant_type(object())


def test_the_flags_drive_the_checks(tmp_path):
    """measures_shape refuses a camera and simulated_dlo refuses plant_dlo, by the flags."""
    (lcm,) = [entry for entry in registry.PLANT_TYPES if entry.measures_shape]
    assert not lcm.simulated_dlo
    tag = lcm.config.__name__
    with pytest.raises(ScenarioError, match="shape_source: expected !GroundTruth"):
        load_scenario(write(tmp_path), "A", f"{{plant: !{tag} {{}}, shape_source: !Camera {{}}}}")
    with pytest.raises(ScenarioError, match="plant_dlo"):
        load_scenario(
            write(tmp_path), "A", f"{{plant: !{tag} {{}}, plant_dlo: {{num_points: 20}}}}"
        )
