"""What the registry's adders receive and return (dlo_drake.registry): the request to add a
plant or a shape source, and the typed handles to what they added."""

import dataclasses
import typing

import numpy as np
from pydrake.lcm import DrakeLcmInterface
from pydrake.systems.framework import Context, InputPort, OutputPort

from dlo_drake.perception.calibration import PlaneCalibration
from dlo_drake.perception.camera import TopCamera
from dlo_drake.perception.vfp_system import VfpShapeSource

if typing.TYPE_CHECKING:
    from dlo_drake.scenario import Scenario


@dataclasses.dataclass(frozen=True)
class PlantRequest:
    """What a plant adder builds from.

    Attributes:
        scenario: the validated scenario (its `plant` is the adder's config).
        initial_points: the initial shape made for the plant's DLO (`plant_dlo`), (N', 2) in m.
        camera: a camera the plant must render its own scene for, when it has a scene (else
            the shape source renders one from the plant's ports); None without a camera.
        lcm: the LCM bus the plant's config names (one DrakeLcm per bus), for plants
            registered with `lcm`; else None.
        desired_points: the desired shape at the controller's N, (N, 2) in m (plants with
            arms check that it is within their reach).
    """

    scenario: "Scenario"
    initial_points: np.ndarray
    camera: TopCamera | None
    lcm: DrakeLcmInterface | None = None
    desired_points: np.ndarray | None = None


@dataclasses.dataclass(frozen=True)
class PlantCamera:
    """The frames of `PlantRequest.camera` that a plant renders in its own scene.

    Attributes:
        color_image: the frames (ImageRgba8U).
        calibration: their pixels <-> metres on the DLO's plane.
        spacing_px: l_s in pixels at the camera's look-at point (the VFP's mask radius).
        start_offset: m from the cable's visible start to c_1 (negative: c_1 is hidden).
    """

    color_image: OutputPort
    calibration: PlaneCalibration
    spacing_px: float
    start_offset: float


@dataclasses.dataclass(frozen=True)
class ArmPorts:
    """The arms' signals a run log records (dlo_drake.io.arm_logger).

    Attributes:
        directives: the model directives the arms come from (path or package:// URL): the
            links' geometry and the kinematics that places them.
        joints: {arm model instance name: output (35)}: the driver's position measured and
            commanded, velocity estimated, torque measured and external, 7 each (rad, rad/s,
            N m), gripper 1's arm first.
        safety_events: outputs (abstract) each a tuple of dlo_drake.hardware.safety.SafetyTally.
        link_counts: {LCM channel: output [used, ignored]}, empty without LCM links.
    """

    directives: str
    joints: dict[str, OutputPort]
    safety_events: tuple[OutputPort, ...] = ()
    link_counts: dict[str, OutputPort] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class Plant:
    """Handles to an added plant. Callables taking a context take the plant system's own.

    Attributes:
        command: input ``gripper_velocity_command`` (6) in m/s and rad/s.
        dlo_points: output, the DLO's N' points (2N') in m.
        shape_time: output, when ``dlo_points`` was measured (1,), s on the diagram's clock, or
            None (a simulated plant's points are of now).
        gripper_poses: output [x1, y1, phi1, x2, y2, phi2] in m and rad.
        settled_initial_points: () -> the shape the DLO settled to at start, (N', 2) in m
            (with real arms: the measured one, known once connected).
        dlo_height: the DLO plane's height above the table, m.
        scene: the plant's SceneGraph query output (Meshcat draws it), or None.
        camera: the frames the plant renders of the request's camera, or None.
        joint_limit_status: output, a `JointLimitStatus` (dlo_drake.status), or None.
        fault: output, a flag set when the robots or the shape went silent, or None.
        connect: () -> None, waits for the hardware before the simulator starts, or None.
        set_initial_state: (context) -> None, completes a new context's state, or None.
        fault_message: (context) -> why the fault flag is set (or None).
        lcm_link_counts: (context) -> {channel: {"used": n, "ignored": m}}, or None.
        arms: the arms' signals for the run log, or None without arms.
    """

    command: InputPort
    dlo_points: OutputPort
    gripper_poses: OutputPort
    settled_initial_points: typing.Callable[[], np.ndarray]
    dlo_height: float = 0.0
    shape_time: OutputPort | None = None
    scene: OutputPort | None = None
    camera: PlantCamera | None = None
    joint_limit_status: OutputPort | None = None
    fault: OutputPort | None = None
    connect: typing.Callable[[], None] | None = None
    set_initial_state: typing.Callable[[Context], None] | None = None
    fault_message: typing.Callable[[Context], str | None] | None = None
    lcm_link_counts: typing.Callable[[Context], dict] | None = None
    arms: ArmPorts | None = None


@dataclasses.dataclass(frozen=True)
class ShapeSourceRequest:
    """What a shape-source adder builds from.

    Attributes:
        scenario: the validated scenario (its `shape_source` is the adder's config).
        plant: the plant's handles.
        true_points: the true DLO points at the controller's N (2N, m): the plant's, or their
            feature points when the plant simulates another number of masses.
    """

    scenario: "Scenario"
    plant: Plant
    true_points: OutputPort


@dataclasses.dataclass(frozen=True)
class ShapeSource:
    """Handles to an added shape source.

    Attributes:
        dlo_points: what the loop sees, the DLO's N points (2N) in m.
        shape_valid: a flag set when ``dlo_points`` is a fresh measurement, or None (always).
        shape_time: when ``dlo_points`` was measured (1,), s on the diagram's clock, or None
            (now).
        vfp: the VFP system, when the points come from frames.
        color_image: the frames the VFP sees (logged), or None.
        calibration: their calibration, or None.
    """

    dlo_points: OutputPort
    shape_valid: OutputPort | None = None
    shape_time: OutputPort | None = None
    vfp: VfpShapeSource | None = None
    color_image: OutputPort | None = None
    calibration: PlaneCalibration | None = None
