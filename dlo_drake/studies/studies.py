"""The paper's simulation studies (its section 6, REFERENCE.md section 8) as lists of runs.

Every study runs on the mass-spring plant with the paper's settings (DLO1, N = 10, lambda =
10 mm, 0.030 m/s and 0.080 rad/s, 20 K iterations, e_mean < 0.01 L) unless it varies one of
them, from the scenarios of `diagrams/mass_spring.yaml` (our own initial shapes):

- `table6`: the four desired shapes U, L, S, M x the five initial shapes (U1..M5), run twice:
  with this project's controller (controller "ours": the online Jacobian correction at its
  default rate) and with the paper's (controller "paper": `broyden_rate: 0`), 20 runs each.
- `n`: N = 8, 10, 12, 14 x U1, L1, S1, M1 x DLO1, DLO2 (the paper's Figs. 15-17): 32 runs,
  also run twice (controllers "ours" and "paper").
- `lambda`: lambda = 1..100 mm in 1 mm steps x U1, U2, L1, L2, S1, S2, M1, M2 (Figs. 22-23):
  800 runs.
- `concavity`: the opposite-concavity scenarios OC1..OC4: 4 runs.
- `isg-vs-linear`: the planners isg, linear and none on every scenario of the file: 72 runs.

Each run's `params` carry `run_id` and the study's parameters (`controller`, `desired_shape`,
`initial`, `dlo`, `step_mm`, ...), which the summaries repeat.
"""

import dataclasses
import json
from pathlib import Path

from dlo_drake.planning.isg import METHODS
from dlo_drake.scenario import load_scenario, scenario_names
from dlo_drake.studies.pool import RunSpec

# The project's scenario file (the studies' scenarios), beside the package in a checkout.
DEFAULT_SCENARIO_FILE = Path(__file__).resolve().parents[2] / "diagrams" / "mass_spring.yaml"
STUDY_NAMES = ("table6", "n", "lambda", "concavity", "isg-vs-linear")
SHAPES = ("U", "L", "S", "M")
NUM_INITIAL_SHAPES = 5
# Controllers compared in table6: None keeps the scenario's (the project default) rate.
CONTROLLERS = {"ours": None, "paper": 0.0}
# The paper's two simulated DLOs (its Table 5), as scenario `dlo` fields.
DLOS = {
    "DLO1": {"length": 0.7, "diameter": 0.007, "youngs_modulus": 126.0e6},
    "DLO2": {"length": 0.5, "diameter": 0.004, "youngs_modulus": 100.0e6},
}
N_VALUES = (8, 10, 12, 14)
LAMBDA_SCENARIOS = ("U1", "U2", "L1", "L2", "S1", "S2", "M1", "M2")
LAMBDA_STEPS_MM = tuple(range(1, 101))
CONCAVITY_SCENARIOS = ("OC1", "OC2", "OC3", "OC4")


@dataclasses.dataclass(frozen=True)
class Study:
    """A named list of runs."""

    name: str
    title: str
    runs: tuple[RunSpec, ...]


def override_string(sections: dict) -> str | None:
    """A scenario override (JSON, which YAML reads) from nested mappings; None when empty."""
    return json.dumps(sections, sort_keys=True) if sections else None


def build_study(name: str, scenario_file: str | Path = DEFAULT_SCENARIO_FILE) -> Study:
    """The runs of study `name` (one of `STUDY_NAMES`) on the scenarios of `scenario_file`.

    Raises:
        ValueError: an unknown study.
        ScenarioError: the file lacks a scenario the study needs or cannot be read.
    """
    if name not in STUDY_NAMES:
        raise ValueError(f"--study must be one of {', '.join(STUDY_NAMES)} or all, got {name!r}")
    path = Path(scenario_file)
    text = path.read_text() if path.is_file() else None
    names = scenario_names(path)  # raises ScenarioError for a missing or malformed file
    families = {}

    def desired_family(scenario: str) -> str:
        if scenario not in families:
            families[scenario] = load_scenario(path, scenario).task.desired.family or "points"
        return families[scenario]

    def spec(scenario: str, sections: dict, run_id: str, **params) -> RunSpec:
        return RunSpec(
            scenario_file=str(path),
            name=scenario,
            override=override_string(sections),
            study=name,
            params={"run_id": f"{name}/{run_id}", "desired_shape": desired_family(scenario)}
            | params,
            scenario_text=text,
        )

    runs = []
    if name == "table6":
        title = "Table 6: four desired shapes x five initial shapes (DLO1, N = 10, 10 mm)"
        for controller, rate in CONTROLLERS.items():
            sections = {} if rate is None else {"controller": {"broyden_rate": rate}}
            for shape in SHAPES:
                for index in range(1, NUM_INITIAL_SHAPES + 1):
                    scenario = f"{shape}{index}"
                    runs.append(
                        spec(
                            scenario,
                            sections,
                            f"{controller}/{scenario}",
                            controller=controller,
                            initial=index,
                        )
                    )
    elif name == "n":
        title = "Number of points N = 8..14, DLO1 and DLO2 (Figs. 15-17)"
        for controller, rate in CONTROLLERS.items():
            for dlo, fields in DLOS.items():
                for num_points in N_VALUES:
                    for shape in SHAPES:
                        scenario = f"{shape}1"
                        sections = {"dlo": fields | {"num_points": num_points}}
                        if rate is not None:
                            sections["controller"] = {"broyden_rate": rate}
                        runs.append(
                            spec(
                                scenario,
                                sections,
                                f"{controller}/{dlo}/N{num_points}/{scenario}",
                                controller=controller,
                                dlo=dlo,
                                initial=1,
                            )
                        )
    elif name == "lambda":
        title = "ISG step lambda = 1..100 mm (Figs. 22-23)"
        for scenario in LAMBDA_SCENARIOS:
            for step_mm in LAMBDA_STEPS_MM:
                runs.append(
                    spec(
                        scenario,
                        {"isg": {"step": step_mm / 1000.0}},
                        f"{scenario}/{step_mm}mm",
                        controller="ours",
                        initial=int(scenario[1:]),
                        step_mm=step_mm,
                    )
                )
    elif name == "concavity":
        title = "Opposite concavity OC1..OC4"
        for scenario in CONCAVITY_SCENARIOS:
            runs.append(spec(scenario, {}, scenario, controller="ours"))
    else:
        title = "ISG vs linear interpolation vs no intermediary shapes, every scenario"
        for scenario in names:
            for method in METHODS:
                runs.append(
                    spec(
                        scenario,
                        {"isg": {"method": method}},
                        f"{scenario}/{method}",
                        controller="ours",
                        planner=method,
                    )
                )
    return Study(name=name, title=title, runs=tuple(runs))
