"""The registry of studies: name -> the module that makes its runs and writes its report.

The paper's simulation studies (its section 6) run on the scenarios of
`diagrams/mass_spring.yaml` (our own initial shapes) with the paper's settings (DLO1, N = 10,
lambda = 10 mm, 0.030 m/s and 0.080 rad/s, 20 K iterations, e_mean < 0.01 L) unless they vary
one of them; `random-targets` draws its own reachable targets on the file's first scenario's
plant. Each module's docstring says what it runs. Adding a study is one module (see
`dlo_drake.studies.base` for what it defines) and one line here.

Each run's `params` carry `run_id` and the study's parameters (`controller`, `desired_shape`,
`initial`, `dlo`, `step_mm`, ...), which the summaries repeat.
"""

import importlib
import types
from pathlib import Path

from dlo_drake.errors import UserError
from dlo_drake.studies.base import DEFAULT_SCENARIO_FILE, RunMaker, Study

REGISTRY = {
    "table6": "dlo_drake.studies.table6",
    "n": "dlo_drake.studies.num_points",
    "lambda": "dlo_drake.studies.lambda_step",
    "concavity": "dlo_drake.studies.concavity",
    "isg-vs-linear": "dlo_drake.studies.isg_vs_linear",
    "random-targets": "dlo_drake.studies.random_targets",
    "shape-latency": "dlo_drake.studies.shape_latency",
}
STUDY_NAMES = tuple(REGISTRY)
# The studies `--study all` runs: the paper's (random-targets has its own --count and --seed).
ALL_STUDIES = ("table6", "n", "lambda", "concavity", "isg-vs-linear")


def study_module(name: str) -> types.ModuleType:
    """The module of study `name`.

    Raises:
        UserError: an unknown study.
    """
    if name not in REGISTRY:
        raise UserError(f"--study must be one of {', '.join(STUDY_NAMES)} or all, got {name!r}")
    return importlib.import_module(REGISTRY[name])


def build_study(name: str, scenario_file: str | Path = DEFAULT_SCENARIO_FILE, **options) -> Study:
    """The runs of study `name` (one of `STUDY_NAMES`) on the scenarios of `scenario_file`.

    Args:
        name: the study.
        scenario_file: the scenario file.
        options: the study's own options (random-targets: `count`, `seed`).

    Raises:
        UserError: an unknown study.
        ScenarioError: the file lacks a scenario the study needs or cannot be read.
    """
    module = study_module(name)
    maker = RunMaker(name, scenario_file)
    return Study(name=name, title=module.TITLE, runs=tuple(module.make_runs(maker, **options)))
