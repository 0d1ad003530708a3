"""A camera process for the real arms: frames from a camera (or a video, a folder, LCM images)
through the VFP, published as the DLO's shape on LCM for `plant: !IiwaLcm`.

    frame source ──color_image, frame_time──▶ VfpShapeSource ──dlo_points, shape_valid,
                                                               shape_time──▶ ShapePublisher

Each frame's valid shape is published once (as drake.lcmt_scope on the scenario's shape
channel), stamped with the frame's capture time on the system clock (utime, µs since the Unix
epoch; `plant: !IiwaLcm {shape_stamps: capture}` predicts the shape now from it): when frames
stop or the VFP fails, nothing is sent, so the controller's shape watchdog
(`plant.shape_timeout`) holds the arms.
"""

import dataclasses
import math
import time

import numpy as np
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder, EventStatus, LeafSystem

from dlo_drake import stop
from dlo_drake.dlo import DloParams
from dlo_drake.hardware.lcm_io import encode_dlo_points
from dlo_drake.perception.calibration import PlaneCalibration
from dlo_drake.perception.frame_sources import FrameSource
from dlo_drake.perception.vfp_config import VfpConfig
from dlo_drake.perception.vfp_system import VfpShapeSource


class ShapePublisher(LeafSystem):
    """Every ``period`` s, publishes ``dlo_points`` (2N, m) as lcmt_scope on `channel` when
    ``shape_valid`` is 1.0 and its ``shape_time`` (s on the diagram's clock, which runs at real
    time) is newer than the last one published, stamped with that time on the system clock
    (µs since the epoch); counts what it published and the ticks it held back (no valid
    shape).

    .. pydrake_system::

        name: ShapePublisher
        input_ports:
        - dlo_points
        - shape_valid
        - shape_time
    """

    def __init__(self, lcm: DrakeLcm, channel: str, num_points: int, period: float):
        super().__init__()
        self._lcm, self._channel = lcm, channel
        self._points = self.DeclareVectorInputPort("dlo_points", 2 * num_points)
        self._valid = self.DeclareVectorInputPort("shape_valid", 1)
        self._time = self.DeclareVectorInputPort("shape_time", 1)
        self.published = 0
        self.held_back = 0
        self._last_published = -math.inf  # The shape_time of the last shape published, s.
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)

    def _publish(self, context):
        if self._valid.Eval(context)[0] < 0.5:
            self.held_back += 1
            return
        shape_time = float(self._time.Eval(context)[0])
        if shape_time <= self._last_published:
            return  # This frame's shape went out already.
        age = context.get_time() - shape_time
        utime = round((time.time() - age) * 1e6)
        self._lcm.Publish(self._channel, encode_dlo_points(self._points.Eval(context), utime))
        self._last_published = shape_time
        self.published += 1


@dataclasses.dataclass(frozen=True)
class CameraShapeProcess:
    """The built camera process: its diagram and the systems a caller reads."""

    diagram: Diagram
    vfp: VfpShapeSource
    publisher: ShapePublisher


def build_camera_shape_process(
    source: FrameSource,
    calibration: PlaneCalibration,
    params: DloParams,
    *,
    lcm: DrakeLcm,
    channel: str,
    period: float,
    clamp_offset: float,
    near_point_m=None,
    config: VfpConfig | None = None,
) -> CameraShapeProcess:
    """Wire a frame source, the VFP and the shape publisher.

    Args:
        source: the frames (dlo_drake.perception.frame_sources).
        calibration: pixels <-> metres on the DLO's plane.
        params: the DLO (N and l_s).
        lcm, channel: where the shape goes.
        period: the VFP and publishing period, s.
        clamp_offset: m along the cable from its visible start to the clamp point c_1
            (negative when c_1 is hidden inside the tool).
        near_point_m: a table point (x, y) in m where l_s is turned into the mask radius in px
            (default: the calibration's image centre).
        config: the VFP's settings (None: the defaults).
    """
    if near_point_m is None:
        if calibration.image_size is None:
            raise ValueError("the calibration has no image_size: give near_point_m")
        width, height = calibration.image_size
        near_point_m = calibration.to_metres(np.array([[width / 2, height / 2]]))[0]
    builder = DiagramBuilder()
    builder.AddNamedSystem("frames", source)
    vfp = builder.AddNamedSystem(
        "vfp",
        VfpShapeSource(
            calibration,
            params.num_points,
            params.segment_length,
            calibration.spacing_px(params.segment_length, near_point_m),
            start_offset=clamp_offset,
            period=period,
            config=config,
        ),
    )
    publisher = builder.AddNamedSystem(
        "publisher", ShapePublisher(lcm, channel, params.num_points, period)
    )
    for port in ("color_image", "frame_time"):
        builder.Connect(source.GetOutputPort(port), vfp.GetInputPort(port))
    for port in ("dlo_points", "shape_valid", "shape_time"):
        builder.Connect(vfp.GetOutputPort(port), publisher.GetInputPort(port))
    diagram = builder.Build()
    diagram.set_name("camera_shape_process")
    return CameraShapeProcess(diagram, vfp, publisher)


def run_camera_shape_process(
    process: CameraShapeProcess, duration: float, realtime_rate: float = 1.0
) -> Simulator:
    """Run the process for `duration` s of its clock, paced at `realtime_rate` (0: free), or
    until a stop is requested (SIGINT / SIGTERM through dlo_drake.stop); returns the simulator
    (its context holds the VFP's failed-frame count)."""
    simulator = Simulator(process.diagram)
    simulator.set_target_realtime_rate(realtime_rate)
    simulator.set_monitor(
        lambda context: (
            EventStatus.ReachedTermination(process.diagram, "stop requested")
            if stop.requested()
            else EventStatus.Succeeded()
        )
    )
    with stop.running():
        simulator.Initialize()
        simulator.AdvanceTo(duration)
    return simulator
