"""The one registry of plant and shape-source types: what a scenario may name and how the
builder adds it.

A scenario's `plant: !Name {...}` and `shape_source: !Name {...}` are tagged unions of the
registered config dataclasses (the tag is the class name); the scenario schema, its checks and
`dlo_drake.diagram.build_diagram` all read this table, so a new type is one entry here plus its
module, never an `isinstance` chain.

To register a plant (e.g. a MultibodyPlant cable, `plant: !MultibodyCable {...}`):

1. Write its config dataclass (fields with defaults and unit comments, loadable by Drake's yaml)
   with a method ``problem(self, field: str) -> str | None`` that names the first bad value as
   ``f"{field}.<name>: expected ..., got ..."``.
2. Write its adder ``add(builder: DiagramBuilder, request: PlantRequest) -> Plant``
   (dlo_drake.diagram.parts): add the plant's systems to `builder` from
   ``request.scenario``, ``request.initial_points`` (the initial shape at the plant's DLO,
   `plant_dlo`) and ``request.camera`` (a camera it must render its own scene for, or None:
   then the camera gets the plant's ``dlo_points`` and ``gripper_poses``), and return the
   `Plant` handles: a system with input ``gripper_velocity_command`` (6, m/s and rad/s) and
   outputs ``dlo_points`` (2N', m) and ``gripper_poses`` (6, m and rad), the settled initial
   shape, and the optional ports and steps the run reads (faults, joint limits, connect...).
3. Add one `PlantType` to `PLANT_TYPES` below naming both.

A shape source is the same with `ShapeSourceType`, an adder
``add(builder, request: ShapeSourceRequest) -> ShapeSource`` and `SHAPE_SOURCE_TYPES`.

The adders are named as "module:function" and imported when a diagram is built, so that loading
or checking a scenario does not import the Drake systems.
"""

import dataclasses
import importlib
import typing

from dlo_drake.perception.source_configs import Camera, GroundTruth
from dlo_drake.plants.configs import IiwaLcm, IiwaSim, MassSpring
from dlo_drake.plants.multibody_cable_config import MultibodyCable


@dataclasses.dataclass(frozen=True)
class PlantType:
    """One kind of plant.

    Attributes:
        config: its scenario dataclass; `plant: !<config.__name__> {...}` selects it.
        add: "module:function" of its adder, (DiagramBuilder, PlantRequest) -> Plant.
        simulated_dlo: the DLO is simulated, so `plant_dlo` (a model mismatch) may be given.
        gripper_slips: `gripper_slips` may be given (the plant simulates them).
        measures_shape: the plant delivers the measured shape itself (real arms: over LCM), so
            the shape source must be `!GroundTruth`.
        wall_clock: real hardware: the run is paced at real time whatever the scenario's
            `simulator_config.target_realtime_rate` (which must then be 0 or 1).
        lcm: the plant talks over the LCM bus its config's `lcm_bus` field names (one of the
            scenario's `lcm_buses`); the adder gets it as `PlantRequest.lcm`.
    """

    config: type
    add: str
    simulated_dlo: bool = True
    gripper_slips: bool = False
    measures_shape: bool = False
    wall_clock: bool = False
    lcm: bool = False


@dataclasses.dataclass(frozen=True)
class ShapeSourceType:
    """One kind of shape source.

    Attributes:
        config: its scenario dataclass; `shape_source: !<config.__name__> {...}` selects it.
        add: "module:function" of its adder, (DiagramBuilder, ShapeSourceRequest) ->
            ShapeSource.
        renders: it renders frames of a camera, its config (a TopCamera): a plant that
            renders its own scene is asked to render this camera.
    """

    config: type
    add: str
    renders: bool = False


# The first entry is the default plant / shape source.
PLANT_TYPES: tuple[PlantType, ...] = (
    PlantType(MassSpring, "dlo_drake.diagram.plants:add_mass_spring", gripper_slips=True),
    PlantType(IiwaSim, "dlo_drake.diagram.plants:add_iiwa_sim"),
    PlantType(MultibodyCable, "dlo_drake.diagram.plants:add_multibody_cable"),
    PlantType(
        IiwaLcm,
        "dlo_drake.diagram.plants:add_iiwa_lcm",
        simulated_dlo=False,
        measures_shape=True,
        wall_clock=True,
        lcm=True,
    ),
)
SHAPE_SOURCE_TYPES: tuple[ShapeSourceType, ...] = (
    ShapeSourceType(GroundTruth, "dlo_drake.diagram.shape_sources:add_ground_truth"),
    ShapeSourceType(Camera, "dlo_drake.diagram.shape_sources:add_camera", renders=True),
)

# The scenario schema's tagged unions.
PlantConfig = typing.Union[tuple(entry.config for entry in PLANT_TYPES)]  # noqa: UP007
ShapeSourceConfig = typing.Union[tuple(entry.config for entry in SHAPE_SOURCE_TYPES)]  # noqa: UP007


def plant_type(config) -> PlantType:
    """The registered type of a plant config."""
    return _find(PLANT_TYPES, config, "plant")


def shape_source_type(config) -> ShapeSourceType:
    """The registered type of a shape-source config."""
    return _find(SHAPE_SOURCE_TYPES, config, "shape source")


def adder(entry: PlantType | ShapeSourceType) -> typing.Callable:
    """The entry's adder function, imported."""
    module, function = entry.add.split(":")
    return getattr(importlib.import_module(module), function)


def _find(entries, config, kind: str):
    for entry in entries:
        if type(config) is entry.config:
            return entry
    known = ", ".join(entry.config.__name__ for entry in entries)
    raise TypeError(f"{type(config).__name__} is not a registered {kind} type (known: {known})")
