"""The typed scenario schema and its layered loading.

A scenario file maps scenario names to scenarios (YAML anchors and merge keys `<<: *base` share
settings between them). Loading is layered as in Drake's `examples/hardware_sim`: the schema's
defaults, then the named scenario, then an optional override string, e.g.
`{isg: {step: 0.02}, task: {desired: {points: [[0, 0], ...]}}}`. Units are SI (m, rad, s, Pa)
except angles given in degrees where the field name says `_deg`.

Every user mistake raises `ScenarioError` with a message naming the file, the scenario and the
field.
"""

import dataclasses
import math
import types
import typing
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_typed
from pydrake.lcm import DrakeLcmParams
from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from dlo_drake.dlo import DloParams
from dlo_drake.errors import UserError
from dlo_drake.perception.source_configs import Camera, GroundTruth
from dlo_drake.plants.configs import ArmsConfig, IiwaLcm, IiwaSim, MassSpring
from dlo_drake.registry import (
    PLANT_TYPES,
    SHAPE_SOURCE_TYPES,
    PlantConfig,
    ShapeSourceConfig,
    plant_type,
    shape_source_type,
)
from dlo_drake.shapes import FAMILIES

DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0"  # LCM's multicast group, this host only.

# The plant and shape-source configs are the registry's (dlo_drake.registry); named here too.
__all__ = [
    "ArmsConfig",
    "Camera",
    "GroundTruth",
    "IiwaLcm",
    "IiwaSim",
    "MassSpring",
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "scenario_names",
    "validate",
]


class ScenarioError(UserError):
    """A scenario that cannot be loaded or run; the message names the field."""


@dataclasses.dataclass
class DloConfig:
    """The DLO (defaults: DLO1 of the paper's Table 5)."""

    length: float = 0.700  # L, m.
    diameter: float = 0.007  # d, m.
    youngs_modulus: float = 126e6  # E, Pa.
    num_points: int = 10  # N, points that represent the DLO (>= 5).


@dataclasses.dataclass
class PlantDloConfig:
    """`plant_dlo: {...}`: the DLO the simulated plant holds, when it is not the one the
    controller assumes (`dlo`): a model-mismatch study. A field left out is `dlo`'s. The
    controller then sees the true cable's N feature points at equal fractions of its length."""

    length: float | None = None  # m.
    diameter: float | None = None  # m.
    youngs_modulus: float | None = None  # Pa.
    num_points: int | None = None  # Masses of the plant's mass-spring model (>= 5).


@dataclasses.dataclass
class GripperSlip:
    """One `gripper_slips` entry: at `time` the DLO's end turns in a simulated tool (it slips)
    and stays turned; the gripper itself does not move."""

    time: float = 0.0  # s.
    gripper: int = 1  # 1 (the tool at c_1) or 2 (the tool at c_N).
    angle_deg: float = 5.0  # Counter-clockwise turn of the DLO end, deg.


@dataclasses.dataclass
class ShapeConfig:
    """A planar shape: a named family placed in the plane, or an explicit point list."""

    family: str = ""  # One of I, U, S, L, M, QSW, HSW (see dlo_drake.shapes); "" with points.
    position: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0])  # c_1, m.
    rotation_deg: float = 0.0  # Counter-clockwise rotation about c_1, degrees.
    mirror: bool = False  # Mirror across the chord c_1-c_N before rotating (flips concavity).
    reverse: bool = False  # Number the points from the other end of the curve.
    # Explicit [[x, y], ...] in m: N points, consecutive distances l_s (within 2 %). When given,
    # it replaces `family` (so an override can swap a named shape for a list).
    points: list[list[float]] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class TaskConfig:
    """Where the DLO starts and the shape it must take."""

    initial: ShapeConfig = dataclasses.field(default_factory=ShapeConfig)
    desired: ShapeConfig = dataclasses.field(default_factory=ShapeConfig)


@dataclasses.dataclass
class IsgConfig:
    """Intermediary shapes generation (dlo_drake.planning.isg)."""

    method: str = "isg"  # "isg", "linear" (baseline) or "none" (desired shape only).
    step: float = 0.010  # lambda, the pivot's displacement between shapes, m.
    pivot: str = "norm"  # sigma by Euclidean displacement ("norm") or by |dy| ("y").


@dataclasses.dataclass
class ControllerConfig:
    """The OCP shape controller and its iteration scheme (docs/method.md, Controller)."""

    period: float = 1.0  # Control period dt, s: one OCP solve per period.
    max_linear_speed: float = 0.030  # v_lin, m/s.
    max_angular_speed: float = 0.080  # v_ang, rad/s.
    cost: str = "sum_of_norms"  # "sum_of_norms" (the paper's SOCP) or "squared" (QP).
    solver: str = "clarabel"  # "clarabel", "osqp" (squared only) or "scs".
    rigidity_decay: float = 1.0  # k of the diminishing-rigidity Jacobian, 1/m.
    # Gain of the online Broyden correction of the Jacobian while on one target, in [0, 1]
    # (dlo_drake.control.jacobian_correction); 0 is the paper's controller.
    broyden_rate: float = 0.5
    # Keep the grippers at most this fraction of the DLO's length apart (the OCP's separation
    # limit, not the paper's): a real cable pulled taut strains it, the clamps and the arms.
    # In (0, 1]; 0: no limit (the paper's OCP).
    max_separation: float = 0.0
    # With a shape source that says when each shape was measured (!GroundTruth {latency}):
    # predict the shape now from it (docs/method.md 3.5); false is the paper's controller.
    compensate_latency: bool = True
    intermediary_tolerance: float = 0.005  # Advance when e_mean to an intermediary < this, m.
    iterations_per_intermediary: int = 20  # ...or after this many iterations on it.
    budget_per_shape: int = 20  # Iteration budget = this x K of the ISG plan.
    threshold: float = 0.0  # Convergence threshold on e_mean, m; 0 means 0.01 L.
    # Stop rule on the final target: "threshold" (the paper's: the first iteration below the
    # threshold) or "settle" (until e_mean stops improving; docs/method.md "Stop rules").
    stop: str = "threshold"


@dataclasses.dataclass
class Scenario:
    """One closed-loop run."""

    dlo: DloConfig = dataclasses.field(default_factory=DloConfig)
    task: TaskConfig = dataclasses.field(default_factory=TaskConfig)
    isg: IsgConfig = dataclasses.field(default_factory=IsgConfig)
    controller: ControllerConfig = dataclasses.field(default_factory=ControllerConfig)
    plant: PlantConfig = dataclasses.field(default_factory=PLANT_TYPES[0].config)
    shape_source: ShapeSourceConfig = dataclasses.field(
        default_factory=SHAPE_SOURCE_TYPES[0].config
    )
    # Drake's simulator settings (pydrake.systems.analysis.SimulatorConfig, its defaults are
    # the Simulator's): target_realtime_rate paces the run at that multiple of real time (0:
    # as fast as possible; real arms always run at 1).
    simulator_config: SimulatorConfig = dataclasses.field(default_factory=SimulatorConfig)
    # LCM buses by name, Drake's DrakeLcmParams (lcm_url, channel_suffix); a plant over LCM
    # names its bus (`plant: !IiwaLcm {lcm_bus: default}`). The default URL's ttl=0 keeps every
    # packet on this host (use ttl=1 to reach the robots' PC).
    lcm_buses: dict[str, DrakeLcmParams] = dataclasses.field(
        default_factory=lambda: {"default": DrakeLcmParams(lcm_url=DEFAULT_LCM_URL)}
    )
    # Faults and model errors of a simulated plant (never with real arms):
    plant_dlo: PlantDloConfig = dataclasses.field(default_factory=PlantDloConfig)
    gripper_slips: list[GripperSlip] = dataclasses.field(default_factory=list)

    def plant_lcm_bus(self) -> DrakeLcmParams:
        """The LCM bus of a plant over LCM (its `lcm_bus` in `lcm_buses`).

        Raises:
            ScenarioError: the plant does not talk over LCM, or names no bus of lcm_buses.
        """
        if not plant_type(self.plant).lcm:
            raise ScenarioError(f"plant !{type(self.plant).__name__} has no LCM bus")
        if self.plant.lcm_bus not in self.lcm_buses:
            raise ScenarioError(
                f"plant.lcm_bus: expected one of lcm_buses ({', '.join(self.lcm_buses)}), "
                f"got {self.plant.lcm_bus!r}"
            )
        return self.lcm_buses[self.plant.lcm_bus]

    def dlo_params(self) -> DloParams:
        """The DLO's parameters, as the controller assumes them."""
        return DloParams(
            self.dlo.length, self.dlo.diameter, self.dlo.youngs_modulus, self.dlo.num_points
        )

    def plant_dlo_params(self) -> DloParams:
        """The DLO the simulated plant holds: `dlo` with the fields `plant_dlo` gives."""
        true = self.plant_dlo
        return DloParams(
            *(
                getattr(self.dlo, key) if getattr(true, key) is None else getattr(true, key)
                for key in ("length", "diameter", "youngs_modulus", "num_points")
            )
        )

    def threshold(self) -> float:
        """The convergence threshold in m (0.01 L unless set)."""
        return self.controller.threshold or 0.01 * self.dlo.length


def scenario_names(path: str | Path) -> list[str]:
    """The names of the scenarios in a file, in file order (names starting with "_" are
    templates for YAML anchors, not scenarios)."""
    return list(_read_raw(Path(path)).keys())


def load_scenario(
    path: str | Path, name: str | None = None, override: str | None = None
) -> Scenario:
    """Load a scenario: the file's scenario `name` (the file's only one when None), then
    `override` (a YAML or JSON mapping) over it, then validate it.

    Raises:
        ScenarioError: naming the file, the scenario and the field at fault.
    """
    path = Path(path)
    raw = _read_raw(path)
    if name is None:
        if len(raw) != 1:
            raise ScenarioError(
                f"{path}: holds {len(raw)} scenarios; choose one with --scenario: " + ", ".join(raw)
            )
        name = next(iter(raw))
    if name not in raw:
        raise ScenarioError(f"{path}: no scenario {name!r}; the file has: {', '.join(raw)}")
    where = f"{path}, scenario {name}"
    scenario = _load_typed(
        where,
        raw[name],
        lambda: yaml_load_typed(
            schema=Scenario, filename=str(path), child_name=name, defaults=Scenario()
        ),
    )
    if override:
        try:
            override_raw = _yaml_load(override)
        except yaml.YAMLError as error:
            raise ScenarioError(
                f"--override is not valid YAML or JSON: {_yaml_problem(error)}"
            ) from None
        if not isinstance(override_raw, dict):
            raise ScenarioError(f"--override must be a mapping, got {override!r}")
        scenario = _load_typed(
            "--override",
            override_raw,
            lambda: yaml_load_typed(schema=Scenario, data=override, defaults=scenario),
        )
    validate(scenario, where)
    return scenario


class _Tagged(dict):
    """A YAML mapping with a type tag (`!IiwaSim {...}`), as read for error messages."""

    tag = ""


class _TagLoader(yaml.SafeLoader):
    """PyYAML's safe loader, also reading Drake's variant tags `!Name {...}`."""


def _construct_tagged(loader: _TagLoader, suffix: str, node: yaml.Node) -> _Tagged:
    value = _Tagged(loader.construct_mapping(node, deep=True) if node.id == "mapping" else {})
    value.tag = suffix
    return value


_TagLoader.add_multi_constructor("!", _construct_tagged)


def _yaml_problem(error: yaml.YAMLError) -> str:
    """PyYAML's error on one line: the problem and where (line and column, from 1)."""
    problem = getattr(error, "problem", None) or str(error).splitlines()[0]
    mark = getattr(error, "problem_mark", None)
    return f"{problem} at line {mark.line + 1}, column {mark.column + 1}" if mark else problem


def _yaml_load(text: str):
    return yaml.load(text, Loader=_TagLoader)


def _read_raw(path: Path) -> dict:
    if not path.is_file():
        raise ScenarioError(f"{path}: no such scenario file")
    try:
        raw = _yaml_load(path.read_text())
    except (OSError, UnicodeDecodeError) as error:
        raise ScenarioError(f"{path}: cannot be read: {error}") from None
    except yaml.YAMLError as error:
        raise ScenarioError(f"{path}: is not valid YAML: {_yaml_problem(error)}") from None
    if not isinstance(raw, dict) or not all(isinstance(v, dict) for v in raw.values()):
        raise ScenarioError(f"{path}: must map scenario names to scenarios (mappings)")
    return {name: value for name, value in raw.items() if not str(name).startswith("_")}


def _load_typed(where: str, raw: dict, load: typing.Callable[[], Scenario]) -> Scenario:
    """Run a Drake typed load; on failure name the field (Drake's messages do not always)."""
    problem = _find_type_problem(Scenario, raw, "")
    if problem:
        raise ScenarioError(f"{where}: {problem}")
    try:
        return load()
    except (RuntimeError, ValueError, TypeError, AssertionError) as error:
        raise ScenarioError(f"{where}: {error}") from None


# Fields that moved, by the schema class that had them: the new place, for the error message.
_MOVED_FIELDS = {
    (IiwaSim, "realtime_rate"): "moved to simulator_config.target_realtime_rate",
    (IiwaLcm, "lcm_url"): (
        "moved to lcm_buses.<bus>.lcm_url (the bus plant.lcm_bus names, default 'default')"
    ),
    (IiwaLcm, "realtime_rate"): (
        "moved: the fake station's pace is `dlo-drake fake-station --realtime-rate`; a run with "
        "the arms is paced at real time"
    ),
}


def _field_types(schema) -> dict | None:
    """{name: type} of a dataclass or of a pydrake config struct (Drake's `__fields__`), else
    None."""
    if dataclasses.is_dataclass(schema):
        return typing.get_type_hints(schema)
    fields = getattr(schema, "__fields__", None)
    if isinstance(schema, type) and isinstance(fields, tuple):
        return {item.name: item.type for item in fields}
    return None


def _find_type_problem(schema, value, field: str) -> str | None:  # noqa: C901  (one branch per YAML type)
    """Walk raw YAML data against the schema; describe the first mismatch, or None."""
    name = field or "the scenario"
    field_types = _field_types(schema)
    if field_types is not None:
        if not isinstance(value, dict):
            return f"{name}: expected a mapping of fields, got {value!r}"
        for key, item in value.items():
            path = f"{field}.{key}" if field else key
            if (schema, key) in _MOVED_FIELDS:
                return f"{path}: {_MOVED_FIELDS[schema, key]}"
            if key not in field_types:
                known = ", ".join(field_types) or "none"
                return f"{path}: unknown field (known: {known})"
            problem = _find_type_problem(field_types[key], item, path)
            if problem:
                return problem
        return None
    origin = typing.get_origin(schema)
    if origin in (typing.Union, types.UnionType):
        options = typing.get_args(schema)
        if value is None and type(None) in options:
            return None
        tag = getattr(value, "tag", "")
        chosen = next((o for o in options if o.__name__ == tag), None) if tag else options[0]
        if chosen is None:
            names = ", ".join("!" + o.__name__ for o in options)
            return f"{name}: unknown type tag !{tag} (known: {names})"
        return _find_type_problem(chosen, value, field)
    if origin is dict:
        if not isinstance(value, dict):
            return f"{name}: expected a mapping, got {value!r}"
        _, item_type = typing.get_args(schema)
        for key, item in value.items():
            problem = _find_type_problem(item_type, item, f"{name}.{key}")
            if problem:
                return problem
        return None
    if origin is list:
        if not isinstance(value, list):
            return f"{name}: expected a list, got {value!r}"
        (item_type,) = typing.get_args(schema)
        for index, item in enumerate(value):
            problem = _find_type_problem(item_type, item, f"{name}[{index}]")
            if problem:
                return problem
        return None
    if schema is float:
        if isinstance(value, bool) or not _parses(float, value):
            return f"{name}: expected a number, got {value!r}"
    elif schema is int:
        if isinstance(value, (bool, float)) or not _parses(int, value):
            return f"{name}: expected an integer, got {value!r}"
    elif schema is bool:
        if not isinstance(value, bool):
            return f"{name}: expected true or false, got {value!r}"
    elif schema is str and not isinstance(value, str):
        return f"{name}: expected a string, got {value!r}"
    return None


def _parses(kind, value) -> bool:
    """Whether Drake's loader can read `value` as `kind` (it also reads numbers in strings,
    e.g. `126e6`, which PyYAML leaves as a string)."""
    if isinstance(value, (list, dict)) or value is None:
        return False
    try:
        kind(value)
    except (TypeError, ValueError):
        return False
    return True


def validate(scenario: Scenario, where: str = "scenario") -> None:  # noqa: C901  (a flat list of checks)
    """Check values that the types alone do not (signs, ranges, names, finiteness).

    Raises:
        ScenarioError: naming the field.
    """

    def fail(field: str, expected: str, value) -> typing.NoReturn:
        raise ScenarioError(f"{where}: {field}: expected {expected}, got {value!r}")

    def positive(field: str, value: float) -> None:
        if not (math.isfinite(value) and value > 0):
            fail(field, "a finite number > 0", value)

    for key in ("length", "diameter", "youngs_modulus"):
        positive(f"dlo.{key}", getattr(scenario.dlo, key))
    if scenario.dlo.num_points < 5:
        fail("dlo.num_points", "an integer >= 5", scenario.dlo.num_points)
    for key in ("period", "max_linear_speed", "max_angular_speed", "rigidity_decay"):
        positive(f"controller.{key}", getattr(scenario.controller, key))
    rate = scenario.controller.broyden_rate
    if not (math.isfinite(rate) and 0.0 <= rate <= 1.0):
        fail("controller.broyden_rate", "a number in [0, 1]", rate)
    separation = scenario.controller.max_separation
    if not (math.isfinite(separation) and 0.0 <= separation <= 1.0):
        fail("controller.max_separation", "a fraction of the DLO's length in [0, 1]", separation)
    positive("controller.intermediary_tolerance", scenario.controller.intermediary_tolerance)
    for key in ("iterations_per_intermediary", "budget_per_shape"):
        if getattr(scenario.controller, key) < 1:
            fail(f"controller.{key}", "an integer >= 1", getattr(scenario.controller, key))
    threshold = scenario.controller.threshold
    if not (math.isfinite(threshold) and threshold >= 0):
        fail("controller.threshold", "a finite number >= 0 (0 means 0.01 L)", threshold)
    choices = {
        "isg.method": (scenario.isg.method, ("isg", "linear", "none")),
        "isg.pivot": (scenario.isg.pivot, ("norm", "y")),
        "controller.cost": (scenario.controller.cost, ("sum_of_norms", "squared")),
        "controller.solver": (scenario.controller.solver, ("clarabel", "osqp", "scs")),
        "controller.stop": (scenario.controller.stop, ("threshold", "settle")),
    }
    for field, (value, allowed) in choices.items():
        if value not in allowed:
            fail(field, "one of " + ", ".join(allowed), value)
    if scenario.controller.solver == "osqp" and scenario.controller.cost != "squared":
        fail("controller.solver", "clarabel or scs for cost sum_of_norms (osqp solves QPs)", "osqp")
    positive("isg.step", scenario.isg.step)
    plant = plant_type(scenario.plant)
    for config, field in ((scenario.plant, "plant"), (scenario.shape_source, "shape_source")):
        problem = config.problem(field)
        if problem:
            raise ScenarioError(f"{where}: {problem}")
    source_tag = "!" + type(scenario.shape_source).__name__
    if (
        plant.measures_shape
        and isinstance(scenario.shape_source, GroundTruth)
        and not scenario.shape_source.ideal
    ):
        fail(
            "shape_source",
            f"!GroundTruth {{}} with plant !{plant.config.__name__} (its shape is measured: "
            "no latency or noise to add)",
            scenario.shape_source,
        )
    if plant.measures_shape and shape_source_type(scenario.shape_source).renders:
        fail(
            "shape_source",
            f"!GroundTruth with plant !{plant.config.__name__} (it measures the shape itself)",
            source_tag,
        )
    _validate_simulator(scenario.simulator_config, plant, fail)
    for bus, params in scenario.lcm_buses.items():
        if not params.lcm_url.startswith(("udpm://", "memq://")):
            fail(
                f"lcm_buses.{bus}.lcm_url", "an LCM URL (udpm://... or memq://...)", params.lcm_url
            )
    if plant.lcm:
        bus = scenario.plant.lcm_bus
        if bus not in scenario.lcm_buses:
            fail("plant.lcm_bus", f"one of lcm_buses ({', '.join(scenario.lcm_buses)})", bus)
        if scenario.lcm_buses[bus].channel_suffix:
            fail(
                f"lcm_buses.{bus}.channel_suffix",
                "'' for the arms' bus (plant.left/right_channel_suffix name their channels)",
                scenario.lcm_buses[bus].channel_suffix,
            )
    for role in ("initial", "desired"):
        _validate_shape(getattr(scenario.task, role), f"task.{role}", fail)
    _validate_plant_faults(scenario, fail, positive)


def _validate_plant_faults(scenario: Scenario, fail, positive) -> None:
    true = scenario.plant_dlo
    given = [key for key, value in dataclasses.asdict(true).items() if value is not None]
    plant = plant_type(scenario.plant)
    if given and not plant.simulated_dlo:
        fail("plant_dlo", "no plant_dlo with real arms (the cable is what it is)", given)
    for key in ("length", "diameter", "youngs_modulus"):
        if getattr(true, key) is not None:
            positive(f"plant_dlo.{key}", getattr(true, key))
    if true.num_points is not None and true.num_points < 5:
        fail("plant_dlo.num_points", "an integer >= 5", true.num_points)
    if scenario.gripper_slips and not plant.gripper_slips:
        slipping = ", ".join("!" + t.config.__name__ for t in PLANT_TYPES if t.gripper_slips)
        fail("gripper_slips", f"slips only on a plant that simulates them ({slipping})", "a slip")
    for index, slip in enumerate(scenario.gripper_slips):
        field = f"gripper_slips[{index}]"
        if not (math.isfinite(slip.time) and slip.time >= 0):
            fail(f"{field}.time", "a finite time >= 0 in s", slip.time)
        if slip.gripper not in (1, 2):
            fail(f"{field}.gripper", "1 or 2", slip.gripper)
        if not (math.isfinite(slip.angle_deg) and abs(slip.angle_deg) < 90):
            fail(f"{field}.angle_deg", "a finite angle in (-90, 90) deg", slip.angle_deg)


def _validate_simulator(config: SimulatorConfig, plant, fail) -> None:
    """The simulator settings Drake's Simulator would reject or that the plant cannot run at."""
    if config.integration_scheme not in GetIntegrationSchemes():
        fail(
            "simulator_config.integration_scheme",
            "one of " + ", ".join(GetIntegrationSchemes()),
            config.integration_scheme,
        )
    rate = config.target_realtime_rate
    if not (math.isfinite(rate) and rate >= 0):
        fail(
            "simulator_config.target_realtime_rate", "a number >= 0 (0: as fast as possible)", rate
        )
    if plant.wall_clock and rate not in (0.0, 1.0):
        fail(
            "simulator_config.target_realtime_rate",
            f"1 (or 0) with plant !{plant.config.__name__}: real arms run at real time",
            rate,
        )
    if not (math.isfinite(config.max_step_size) and config.max_step_size > 0):
        fail("simulator_config.max_step_size", "a finite number > 0 in s", config.max_step_size)
    if not (math.isfinite(config.accuracy) and config.accuracy > 0):
        fail("simulator_config.accuracy", "a finite number > 0", config.accuracy)
    if not (math.isfinite(config.start_time) and config.start_time == 0):
        fail("simulator_config.start_time", "0 (a run starts at t = 0 s)", config.start_time)


def _validate_shape(shape: ShapeConfig, field: str, fail) -> None:
    if shape.points:
        return  # Checked against the DLO when the shape is made (dlo_drake.task_shapes).
    if shape.family not in FAMILIES:
        fail(f"{field}.family", "one of " + ", ".join(FAMILIES) + " (or give points)", shape.family)
    if len(shape.position) != 2 or not np.all(np.isfinite(shape.position)):
        fail(f"{field}.position", "[x, y] in m, finite", shape.position)
    if not math.isfinite(shape.rotation_deg):
        fail(f"{field}.rotation_deg", "a finite angle in degrees", shape.rotation_deg)
