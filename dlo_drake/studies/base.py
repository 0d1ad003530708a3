"""What every study module shares: the `Study` it returns, the paper's settings it varies and
`RunMaker`, which turns (scenario, override, parameters) into a `RunSpec`.

A study module (`table6`, `num_points`, ...) defines:

- `NAME` and `TITLE`;
- `IN_ALL`: whether `--study all` runs it;
- `PAPER`: whether its report compares with the paper (then the optimality search runs for its
  desired shapes and its report ends with the optimality gap and "What differs from the paper");
- `make_runs(maker, **options) -> list[RunSpec]` (options: the command's `count`, `seed` and
  `initial_shapes`, see `initial_shapes_of`);
- `report(summaries, limits, out, meta) -> (markdown, figure paths)`;
- `headlines(summaries) -> list[str]`: the markdown bullets of the `all` index.
- optionally `DROPPED_FIELDS`: summary fields left out of its JSON file.
"""

import dataclasses
import json
from pathlib import Path

from dlo_drake.errors import UserError
from dlo_drake.scenario import ScenarioError, load_scenario, scenario_names
from dlo_drake.studies.pool import RunSpec

# The project's scenario file (the studies' scenarios), beside the package in a checkout.
DEFAULT_SCENARIO_FILE = Path(__file__).resolve().parents[2] / "diagrams" / "mass_spring.yaml"
SHAPES = ("U", "L", "S", "M")
NUM_INITIAL_SHAPES = 5
# Controllers compared: None keeps the scenario's (the project default) Broyden rate; 0 is the
# paper's controller.
CONTROLLERS = {"ours": None, "paper": 0.0}
# The paper's two simulated DLOs (its Table 5), as scenario `dlo` fields.
DLOS = {
    "DLO1": {"length": 0.7, "diameter": 0.007, "youngs_modulus": 126.0e6},
    "DLO2": {"length": 0.5, "diameter": 0.004, "youngs_modulus": 100.0e6},
}


@dataclasses.dataclass(frozen=True)
class Study:
    """A named list of runs."""

    name: str
    title: str
    runs: tuple[RunSpec, ...]


def plant_of(scenario_file: str | Path) -> str:
    """The plant type (its scenario tag, e.g. "MultibodyCable") of the file's first scenario;
    every study runs on the plant its scenario file names.

    Raises:
        ScenarioError: the file is missing, malformed or has no scenario.
    """
    names = scenario_names(Path(scenario_file))
    if not names:
        raise ScenarioError(f"{scenario_file}: the file has no scenario")
    return type(load_scenario(Path(scenario_file), names[0]).plant).__name__


def initial_shapes_of(options: dict) -> range:
    """The initial shapes 1..K that the studies with five initial shapes per desired shape run
    (option `initial_shapes`, K in 1..5; default all five): a smaller K is a subset of the study.

    Raises:
        UserError: K out of range.
    """
    count, top = options.get("initial_shapes", NUM_INITIAL_SHAPES), NUM_INITIAL_SHAPES
    if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= top:
        raise UserError(f"--initial-shapes must be an integer in 1..{top}, got {count!r}")
    return range(1, count + 1)


def is_named_initial_shape(scenario: str, shape_indices: range) -> bool:
    """False for a scenario named "<U|L|S|M><i>" with initial shape i outside `shape_indices`
    (left out of a subset); True for every other scenario."""
    shape, index = scenario[:1], scenario[1:]
    if shape not in SHAPES or not index.isdigit():
        return True
    return int(index) in shape_indices


def controller_sections(rate: float | None) -> dict:
    """The scenario override of controller `CONTROLLERS[name]`'s Broyden rate (none: ours)."""
    return {} if rate is None else {"controller": {"broyden_rate": rate}}


def override_string(sections: dict) -> str | None:
    """A scenario override (JSON, which YAML reads) from nested mappings; None when empty."""
    return json.dumps(sections, sort_keys=True) if sections else None


class RunMaker:
    """Makes the `RunSpec`s of study `study` on the scenarios of `scenario_file`.

    Raises:
        ScenarioError: the file is missing or malformed.
    """

    def __init__(self, study: str, scenario_file: str | Path):
        self.study = study
        self.path = Path(scenario_file)
        self.text = self.path.read_text() if self.path.is_file() else None
        self.names = scenario_names(self.path)  # raises ScenarioError for a bad file
        self._families: dict[str, str] = {}

    @property
    def plant(self) -> str:
        """The plant type of the file's first scenario (its tag: "MassSpring", ...)."""
        return plant_of(self.path)

    def desired_family(self, scenario: str) -> str:
        """The named family of the scenario's desired shape ("points" for a point list)."""
        if scenario not in self._families:
            desired = load_scenario(self.path, scenario).task.desired
            self._families[scenario] = desired.family or "points"
        return self._families[scenario]

    def spec(
        self, scenario: str, sections: dict, run_id: str, label: str | None = None, **params
    ) -> RunSpec:
        """The run of `scenario` with the override `sections`, named `label` in its summary
        (default: the scenario's name); `params` go into its summary with `run_id`
        ("STUDY/run_id") and `desired_shape` (unless given)."""
        fields = {"run_id": f"{self.study}/{run_id}"}
        if "desired_shape" not in params:
            fields["desired_shape"] = self.desired_family(scenario)
        return RunSpec(
            scenario_file=str(self.path),
            name=scenario,
            override=override_string(sections),
            study=self.study,
            params=fields | params,
            scenario_text=self.text,
            label=label,
        )
