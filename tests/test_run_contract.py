"""The run contract: the typed summary, the outcomes, the errors and their exit statuses."""

import importlib
import inspect
import json
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import dlo_drake
from dlo_drake.cli import main
from dlo_drake.errors import DloDrakeError, LinkError, UserError
from dlo_drake.exit_codes import error_exit_status, outcome_exit_status
from dlo_drake.io.run_summary import RunSummary
from dlo_drake.outcome import Outcome
from dlo_drake.scenario import ScenarioError, load_scenario
from dlo_drake.simulation import run

REPO = Path(__file__).parents[1]
MASS_SPRING = REPO / "diagrams" / "mass_spring.yaml"


@pytest.fixture(scope="module")
def u1_outputs(tmp_path_factory):
    """U1 run through run(out_dir=...): its result and output folder."""
    out = tmp_path_factory.mktemp("u1")
    return run(load_scenario(MASS_SPRING, "U1"), name="U1", out_dir=out), out


def test_summary_json_round_trips_to_the_same_run_summary(u1_outputs):
    """summary.json read back with RunSummary.load equals the in-memory summary."""
    result, out = u1_outputs
    loaded = RunSummary.load(out / "summary.json")
    assert loaded == result.summary
    assert loaded.outcome is Outcome.CONVERGED
    assert json.loads((out / "summary.json").read_text()) == result.summary.to_dict()


def test_the_log_holds_the_same_summary_as_summary_json(u1_outputs):
    """One in-memory summary is written to both the log and summary.json."""
    from dlo_drake.io.mcap_log import read_run

    _result, out = u1_outputs
    assert read_run(out / "run.mcap").summary == RunSummary.load(out / "summary.json")
    assert {p.name for p in out.iterdir()} >= {
        "run.mcap",
        "summary.json",
        "shapes.png",
        "error.png",
        "report.md",
    }


def test_fields_of_other_plants_are_left_out_of_summary_json(u1_outputs):
    """A ground-truth mass-spring run writes no camera or arm fields."""
    result, _ = u1_outputs
    written = result.summary.to_dict()
    assert "vfp_final_points" not in written and "lcm_links" not in written
    assert written["outcome"] == "converged" and type(written["outcome"]) is str


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.pop("iterations"), "no field 'iterations'"),
        (lambda d: d.update(colour="red"), "unknown summary field 'colour'"),
        (lambda d: d.update(outcome="won"), "outcome: expected one of converged"),
    ],
)
def test_a_bad_summary_names_the_field(u1_outputs, tmp_path, change, message):
    """A summary.json with a missing, unknown or bad field raises UserError naming it."""
    data = u1_outputs[0].summary.to_dict()
    change(data)
    path = tmp_path / "summary.json"
    path.write_text(json.dumps(data))
    with pytest.raises(UserError, match=message) as raised:
        RunSummary.load(path)
    assert str(path) in str(raised.value)


def test_outcomes_map_to_exit_statuses():
    """Completed runs exit 0, silent links 3, interruption 130; every outcome has a status."""
    assert {outcome: outcome_exit_status(outcome) for outcome in Outcome} == {
        Outcome.CONVERGED: 0,
        Outcome.BUDGET_EXHAUSTED: 0,
        Outcome.MEASURED_CONVERGED: 0,
        Outcome.PLANT_FAILED: 0,
        Outcome.FAULT: 3,
        Outcome.SHAPE_SOURCE_FAILED: 3,
        Outcome.INTERRUPTED: 130,
    }


def test_errors_map_to_exit_statuses():
    """User mistakes exit 2, silent links 3, other reported errors 1."""
    assert error_exit_status(ScenarioError("x")) == 2
    assert error_exit_status(LinkError("x")) == 3
    assert error_exit_status(DloDrakeError("x")) == 1


def test_every_error_class_of_the_package_derives_from_the_one_base():
    """Each public exception class defined in dlo_drake is a DloDrakeError (none is a
    ValueError, so a numpy or Drake error is never taken for a user mistake)."""
    strays = []
    for module_info in pkgutil.walk_packages(dlo_drake.__path__, "dlo_drake."):
        module = importlib.import_module(module_info.name)
        for name, value in vars(module).items():
            if (
                inspect.isclass(value)
                and not name.startswith("_")
                and issubclass(value, BaseException)
                and value.__module__ == module.__name__
                and not issubclass(value, DloDrakeError)
            ):
                strays.append(f"{module.__name__}.{name}")
    assert strays == []


def test_a_user_mistake_exits_2_with_one_line(capsys):
    """A bad field prints one line naming it, no traceback."""
    status = main(["run", str(MASS_SPRING), "--scenario", "U1", "--override", "{isg: {step: -1}}"])
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and "isg.step" in err and "Traceback" not in err


BUG_IN_THE_PLANT = """
import sys
from dlo_drake.plants import mass_spring_system
def broken(*args, **kwargs):
    raise ZeroDivisionError("a bug in the plant")
mass_spring_system.MassSpringPlant._step = broken
from dlo_drake.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_an_exception_inside_a_plant_shows_its_traceback_and_exits_1(tmp_path):
    """A bug is not a user mistake: the CLI lets it through (traceback, exit 1)."""
    argv = ["run", str(MASS_SPRING), "--scenario", "U1", "--out", str(tmp_path), "--quiet"]
    done = subprocess.run(
        [sys.executable, "-c", BUG_IN_THE_PLANT, *argv],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=REPO,
    )
    assert done.returncode == 1
    assert "Traceback" in done.stderr and "ZeroDivisionError: a bug in the plant" in done.stderr


def test_the_public_api_keeps_its_import_paths():
    """The names users import keep their modules across the restructuring."""
    from dlo_drake.control.jacobian import diminishing_rigidity_jacobian
    from dlo_drake.dlo import DloParams
    from dlo_drake.io.mcap_log import McapLogger, read_run
    from dlo_drake.planning.isg import generate_intermediary_shapes
    from dlo_drake.plants.mass_spring import MassSpringModel
    from dlo_drake.simulation import RunResult, run

    assert all(
        callable(thing)
        for thing in (
            diminishing_rigidity_jacobian,
            DloParams,
            McapLogger,
            read_run,
            generate_intermediary_shapes,
            MassSpringModel,
            RunResult,
            run,
        )
    )
