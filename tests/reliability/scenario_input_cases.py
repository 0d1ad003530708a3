"""Malformed scenario input: each case is a scenario file's text or an override, and the field
(or file problem) its one-line error must name. Shared by the test and the table generator."""

import dataclasses

BASE = """
A:
  task:
    initial: {family: I}
    desired: {family: U, position: [0.1, 0.0]}
"""


@dataclasses.dataclass(frozen=True)
class Case:
    """One malformed input: `file_text` replaces the file when given; `override` is applied."""

    name: str
    fault: str
    expected: str  # a substring of the one-line error
    override: str | None = None
    file_text: str | None = None
    scenario: str = "A"  # The --scenario given.


POINTS_9 = [[0.7 / 9 * i, 0.0] for i in range(9)]
POINTS_10_BAD_SEGMENT = [*POINTS_9, [0.9, 0.0]]
_LS = 0.7 / 9
# A square loop closing through its own first point, then a straight tail: it crosses itself.
LOOP = [[0.0, 0.0], [_LS, 0.0], [_LS, _LS], [0.0, _LS], [0.0, 0.0]] + [
    [-_LS * k, 0.0] for k in range(1, 6)
]

CASES = [
    Case(
        "unknown top-level key",
        "{dlo_params: {length: 0.7}}",
        "dlo_params",
        override="{dlo_params: {length: 0.7}}",
    ),
    Case("unknown nested key", "dlo.lenght", "lenght", override="{dlo: {lenght: 0.7}}"),
    Case(
        "string for a number", "dlo.length: thick", "dlo.length", override="{dlo: {length: thick}}"
    ),
    Case(
        "list for a number",
        "controller.period: [1]",
        "controller.period",
        override="{controller: {period: [1]}}",
    ),
    Case(
        "float for an integer",
        "dlo.num_points: 10.5",
        "dlo.num_points",
        override="{dlo: {num_points: 10.5}}",
    ),
    Case("zero length", "dlo.length: 0", "dlo.length", override="{dlo: {length: 0}}"),
    Case(
        "negative diameter",
        "dlo.diameter: -0.007",
        "dlo.diameter",
        override="{dlo: {diameter: -0.007}}",
    ),
    Case(
        "NaN modulus",
        "dlo.youngs_modulus: .nan",
        "dlo.youngs_modulus",
        override="{dlo: {youngs_modulus: .nan}}",
    ),
    Case("infinite length", "dlo.length: .inf", "dlo.length", override="{dlo: {length: .inf}}"),
    Case("N < 5", "dlo.num_points: 4", "dlo.num_points", override="{dlo: {num_points: 4}}"),
    Case("lambda = 0", "isg.step: 0", "isg.step", override="{isg: {step: 0}}"),
    Case("lambda < 0", "isg.step: -0.01", "isg.step", override="{isg: {step: -0.01}}"),
    Case(
        "unknown ISG method", "isg.method: spline", "isg.method", override="{isg: {method: spline}}"
    ),
    Case(
        "zero period",
        "controller.period: 0",
        "controller.period",
        override="{controller: {period: 0}}",
    ),
    Case(
        "negative speed",
        "controller.max_linear_speed: -1",
        "controller.max_linear_speed",
        override="{controller: {max_linear_speed: -1}}",
    ),
    Case(
        "OSQP with the SOCP",
        "controller.solver: osqp",
        "controller.solver",
        override="{controller: {solver: osqp}}",
    ),
    Case(
        "Broyden rate > 1",
        "controller.broyden_rate: 2",
        "controller.broyden_rate",
        override="{controller: {broyden_rate: 2}}",
    ),
    Case(
        "unknown shape family",
        "task.desired.family: Z",
        "task.desired.family",
        override="{task: {desired: {family: Z}}}",
    ),
    Case(
        "position of one number",
        "task.initial.position: [1]",
        "task.initial.position",
        override="{task: {initial: {position: [1]}}}",
    ),
    Case(
        "point list of the wrong size",
        "9 points for N = 10",
        "task.desired.points",
        override="{task: {desired: {points: %s}}}" % POINTS_9,
    ),
    Case(
        "point list with a long segment",
        "one segment 0.28 m",
        "task.desired.points",
        override="{task: {desired: {points: %s}}}" % POINTS_10_BAD_SEGMENT,
    ),
    Case(
        "point list not pairs",
        "[[0, 0, 0]]",
        "task.desired.points",
        override="{task: {desired: {points: [[0, 0, 0]]}}}",
    ),
    Case(
        "self-intersecting desired shape",
        "a loop through its own first point",
        "crosses itself",
        override="{task: {desired: {points: %s}}}" % LOOP,
    ),
    Case(
        "unknown plant tag",
        "plant: !Robot {}",
        "unknown type tag !Robot",
        override="{plant: !Robot {}}",
    ),
    Case(
        "unknown plant field",
        "plant: !IiwaSim {time_stp: 0.002}",
        "plant.time_stp",
        override="{plant: !IiwaSim {time_stp: 0.002}}",
    ),
    Case(
        "negative plant time step",
        "plant: !IiwaSim {time_step: -1}",
        "plant.time_step",
        override="{plant: !IiwaSim {time_step: -1}}",
    ),
    Case(
        "bad LCM URL",
        "lcm_buses: {default: {lcm_url: http://x}}",
        "lcm_buses.default.lcm_url",
        override="{plant: !IiwaLcm {}, lcm_buses: {default: {lcm_url: 'http://x'}}}",
    ),
    Case(
        "moved field",
        "plant: !IiwaSim {realtime_rate: 1}",
        "plant.realtime_rate: moved to simulator_config.target_realtime_rate",
        override="{plant: !IiwaSim {realtime_rate: 1}}",
    ),
    Case(
        "empty workspace box",
        "workspace [1, 0, 0, 1]",
        "plant.workspace",
        override="{plant: !IiwaLcm {workspace: [1.0, 0.0, 0.0, 1.0]}}",
    ),
    Case(
        "initial shape out of the arms' reach",
        "initial shape 3 m away on the arms",
        "out of its reach",
        override="{plant: !IiwaSim {}, task: {initial: {position: [3.0, 0.0]}}}",
    ),
    Case(
        "desired shape out of the arms' reach",
        "desired shape 3 m away on the arms",
        "desired pose of iiwa_left's clamp",
        override="{plant: !IiwaSim {}, task: {desired: {position: [3.0, 0.0]}}}",
    ),
    Case(
        "negative true DLO length",
        "plant_dlo: {length: -0.7}",
        "plant_dlo.length",
        override="{plant_dlo: {length: -0.7}}",
    ),
    Case(
        "true DLO with real arms",
        "plant_dlo with plant !IiwaLcm",
        "plant_dlo",
        override="{plant: !IiwaLcm {}, plant_dlo: {num_points: 30}}",
    ),
    Case(
        "slip in a third gripper",
        "gripper_slips: [{gripper: 3}]",
        "gripper_slips[0].gripper",
        override="{gripper_slips: [{time: 5, gripper: 3}]}",
    ),
    Case(
        "slip of NaN degrees",
        "gripper_slips: [{angle_deg: .nan}]",
        "gripper_slips[0].angle_deg",
        override="{gripper_slips: [{angle_deg: .nan}]}",
    ),
    Case(
        "frame drop fraction > 1",
        "shape_source: !Camera {faults: {drop_fraction: 1.5}}",
        "shape_source.faults.drop_fraction",
        override="{shape_source: !Camera {faults: {drop_fraction: 1.5}}}",
    ),
    Case(
        "no pixel samples",
        "shape_source: !Camera {pixel_samples: 0}",
        "shape_source.pixel_samples",
        override="{shape_source: !Camera {pixel_samples: 0}}",
    ),
    Case("override not a mapping", "--override '[1, 2]'", "--override", override="[1, 2]"),
    Case("override not YAML", "--override '{a: [1'", "--override", override="{a: [1"),
    Case("scenario file not YAML", "A: [unclosed", "not valid YAML", file_text="A: [unclosed"),
    Case("scenario file a list", "- 1", "must map scenario names", file_text="- 1\n- 2\n"),
    Case("unknown scenario name", "--scenario B in a file holding A", "no scenario", scenario="B"),
]
