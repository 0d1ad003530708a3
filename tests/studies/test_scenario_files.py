"""The studies' scenario files on other plants: diagrams/multibody.yaml holds the same 24
scenarios as diagrams/mass_spring.yaml on the MultibodyPlant cable, and
diagrams/paper_hardware.yaml the paper's hardware experiment (its section 7)."""

import dataclasses
from pathlib import Path

import pytest

from dlo_drake.perception.source_configs import Camera
from dlo_drake.plants.configs import MassSpring
from dlo_drake.plants.multibody_cable_config import MultibodyCable
from dlo_drake.scenario import load_scenario, scenario_names
from dlo_drake.studies.base import plant_of

DIAGRAMS = Path(__file__).resolve().parents[2] / "diagrams"
MASS_SPRING = DIAGRAMS / "mass_spring.yaml"
MULTIBODY = DIAGRAMS / "multibody.yaml"
PAPER_HARDWARE = DIAGRAMS / "paper_hardware.yaml"


def test_multibody_file_has_the_mass_spring_scenarios_on_the_cable():
    """Every scenario of multibody.yaml is the mass-spring one with the plant swapped for the
    default MultibodyCable: same names, same tasks, same everything else."""
    names = scenario_names(MULTIBODY)
    assert names == scenario_names(MASS_SPRING) and len(names) == 24
    for name in names:
        cable = load_scenario(MULTIBODY, name)
        mass_spring = load_scenario(MASS_SPRING, name)
        assert cable.plant == MultibodyCable() and mass_spring.plant == MassSpring()
        assert cable.task == mass_spring.task
        # repr: Drake's SimulatorConfig and DrakeLcmParams compare by identity.
        assert repr(dataclasses.replace(cable, plant=mass_spring.plant)) == repr(mass_spring)
    assert plant_of(MULTIBODY) == "MultibodyCable" and plant_of(MASS_SPRING) == "MassSpring"


def test_paper_hardware_file_has_the_papers_cable_threshold_and_camera():
    """U, L, S, M and four opposite-concavity cases with L = 350 mm, d = 9 mm, a 10 mm
    threshold and the top camera on the cable plant."""
    names = scenario_names(PAPER_HARDWARE)
    assert names == ["P7_U", "P7_L", "P7_S", "P7_M", "P7_OC1", "P7_OC2", "P7_OC3", "P7_OC4"]
    for name in names:
        scenario = load_scenario(PAPER_HARDWARE, name)
        assert (scenario.dlo.length, scenario.dlo.diameter) == (0.35, 0.009)
        assert scenario.dlo.num_points == 10 and scenario.isg.step == pytest.approx(0.010)
        assert scenario.threshold() == pytest.approx(0.010)
        assert isinstance(scenario.plant, MultibodyCable)
        assert isinstance(scenario.shape_source, Camera)
    for shape in "USLM":
        assert load_scenario(PAPER_HARDWARE, f"P7_{shape}").task.desired.family == shape
    for index in range(1, 5):
        task = load_scenario(PAPER_HARDWARE, f"P7_OC{index}").task
        assert task.initial.family == task.desired.family and task.initial.mirror
        assert task == load_scenario(MASS_SPRING, f"OC{index}").task
