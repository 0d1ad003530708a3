"""The package's layers: every module imports only from its own layer or the layers below, and no
two units (subpackages or top-level modules) import each other, even through others.

The order, lowest first (docs/method.md, Layers, says why):

    core        dlo, shapes, metrics, geometry, dlo_geometry, errors, exit_codes, models,
                outcome, status, stop
    algorithms  planning, control
    perception  perception
    plants      plants
    hardware    hardware
    records     io, viz
    app         registry, scenario, task, diagram, summarize, run_outputs, simulation, sweep,
                studies, commands, cli, testing (synthetic frames for tests and benchmarks)

Every import counts, including those inside functions (the package defers heavy imports there).
A new subpackage or top-level module must be given a layer here.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = "dlo_drake"
ROOT = Path(__file__).resolve().parents[1] / PACKAGE
CORE = {"dlo", "shapes", "metrics", "geometry", "dlo_geometry", "errors", "exit_codes", "models"}
APP = {
    "registry",
    "testing",
    "scenario",
    "task",
    "diagram",
    "summarize",
    "run_outputs",
    "simulation",
    "sweep",
}
LAYERS = (
    ("core", CORE | {"outcome", "status", "stop"}),
    ("algorithms", {"planning", "control"}),
    ("perception", {"perception"}),
    ("plants", {"plants"}),
    ("hardware", {"hardware"}),
    ("records", {"io", "viz"}),
    ("app", APP | {"studies", "commands", "cli"}),
)
LAYER_OF = {unit: rank for rank, (_, units) in enumerate(LAYERS) for unit in units}
LAYER_OF[PACKAGE] = 0  # dlo_drake/__init__.py


def unit_of(module: str) -> str:
    """'plants' for dlo_drake.plants.mass_spring, 'cli' for dlo_drake.cli, the package itself
    for dlo_drake."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else PACKAGE


def imported_modules(source: str, module: str) -> list[tuple[int, str]]:
    """(line, module) of every import of the package in `source`, at any depth.

    `from dlo_drake import stop` imports dlo_drake.stop; relative imports are reported as
    themselves (".x") so that the caller can reject them.
    """
    found = []
    for node in ast.walk(ast.parse(source, filename=module)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                found.append((node.lineno, "." * node.level + (node.module or "")))
            elif node.module == PACKAGE:
                found += [(node.lineno, f"{PACKAGE}.{alias.name}") for alias in node.names]
            elif node.module:
                found.append((node.lineno, node.module))
    return [(line, name) for line, name in found if name.split(".")[0] in (PACKAGE, "")]


def layer_problems(sources: dict[str, str]) -> list[str]:
    """Every import that goes up a layer, every unit without a layer, every relative import,
    and every cycle between units, for `sources` {module name: source text}."""
    problems, edges = [], {}
    for module, source in sorted(sources.items()):
        unit = unit_of(module)
        if unit not in LAYER_OF:
            problems.append(f"{module}: {unit!r} has no layer in tests/test_layers.py")
            continue
        for line, name in imported_modules(source, module):
            if name.startswith("."):
                problems.append(f"{module}:{line}: relative import {name!r}")
                continue
            target = unit_of(name)
            if target not in LAYER_OF:
                target = PACKAGE  # a name defined in dlo_drake/__init__.py
            if LAYER_OF[target] > LAYER_OF[unit]:
                problems.append(
                    f"{module}:{line}: imports {name} ({LAYERS[LAYER_OF[target]][0]}) from "
                    f"the lower layer {LAYERS[LAYER_OF[unit]][0]}"
                )
            if target != unit:
                edges.setdefault(unit, set()).add(target)
    problems += [f"import cycle: {' -> '.join(cycle)}" for cycle in _cycles(edges)]
    return problems


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """One cycle (closed path of units) per strongly connected component of more than one."""
    cycles, done = [], set()
    for start in sorted(edges):
        if start in done:
            continue
        reach = _reachable(edges, start)
        component = sorted(u for u in reach if start in _reachable(edges, u))
        done.update(component or [start])
        if component:
            cycles.append(_path_back(edges, start, set(component)))
    return cycles


def _reachable(edges: dict[str, set[str]], start: str) -> set[str]:
    """Units reachable from `start` by one import or more (itself only through a cycle)."""
    seen, stack = set(), list(edges.get(start, ()))
    while stack:
        unit = stack.pop()
        if unit not in seen:
            seen.add(unit)
            stack += edges.get(unit, ())
    return seen


def _path_back(edges: dict[str, set[str]], start: str, component: set[str]) -> list[str]:
    """A shortest closed path start -> ... -> start inside `component` (breadth first)."""
    previous, frontier = {}, [start]
    while frontier:
        following = []
        for unit in frontier:
            for target in sorted(edges.get(unit, ()) & component):
                if target == start:
                    path = [unit]
                    while path[-1] != start:
                        path.append(previous[path[-1]])
                    return [start, *reversed(path[:-1]), start]
                if target not in previous:
                    previous[target] = unit
                    following.append(target)
        frontier = following
    raise AssertionError("not a cycle")


def package_sources() -> dict[str, str]:
    """{module name: source} of every module of the package."""
    sources = {}
    for path in sorted(ROOT.rglob("*.py")):
        parts = path.relative_to(ROOT.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        sources[".".join(parts)] = path.read_text()
    return sources


def test_package_imports_go_down_the_layers_without_cycles():
    """No module of the package imports from a higher layer, and units form no cycle."""
    sources = package_sources()
    assert len(sources) > 50
    problems = layer_problems(sources)
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize(
    "sources, expected",
    [
        (
            {"dlo_drake.shapes": "def f():\n    from dlo_drake.plants.mass_spring import M\n"},
            "dlo_drake.shapes:2: imports dlo_drake.plants.mass_spring (plants) from the lower "
            "layer core",
        ),
        (
            {"dlo_drake.plants.a": "import dlo_drake.hardware.lcm_io\n"},
            "dlo_drake.plants.a:1: imports dlo_drake.hardware.lcm_io (hardware) from the lower "
            "layer plants",
        ),
        (
            {
                "dlo_drake.planning.isg": "from dlo_drake.control import ocp\n",
                "dlo_drake.control.ocp": "from dlo_drake.planning.isg import x\n",
            },
            "import cycle: control -> planning -> control",
        ),
        (
            {
                "dlo_drake.task": "from dlo_drake import scenario\n",
                "dlo_drake.scenario": "from dlo_drake.cli import main\n",
                "dlo_drake.cli": "import dlo_drake.task\n",
            },
            "import cycle: cli -> task -> scenario -> cli",
        ),
        ({"dlo_drake.io.a": "from . import b\n"}, "dlo_drake.io.a:1: relative import '.'"),
        (
            {"dlo_drake.newthing": "import numpy\n"},
            "dlo_drake.newthing: 'newthing' has no layer in tests/test_layers.py",
        ),
    ],
)
def test_checker_reports_each_kind_of_violation(sources, expected):
    """The checker names an upward import (also inside a function), a cycle, a relative import
    and a unit without a layer."""
    assert layer_problems(sources) == [expected]


def test_checker_accepts_downward_and_same_layer_imports():
    """Imports down the layers, inside a subpackage and between units of one layer pass."""
    sources = {
        "dlo_drake.plants.a": "from dlo_drake.perception.camera import X\nimport numpy\n",
        "dlo_drake.plants.b": "from dlo_drake.plants.a import X\nfrom dlo_drake import stop\n",
        "dlo_drake.viz.v": "from dlo_drake.io.run_record import RunRecord\n",
        "dlo_drake": "",
    }
    assert layer_problems(sources) == []
