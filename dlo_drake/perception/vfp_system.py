"""The VFP as a Drake system: camera frames in, DLO points in metres out."""

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer
from pydrake.systems.sensors import ImageRgba8U

from dlo_drake.errors import LinkError
from dlo_drake.perception.calibration import PlaneCalibration
from dlo_drake.perception.vfp import VfpConfig, VfpError, detect
from dlo_drake.perception.vfp_sampling import arc_length
from dlo_drake.shapes import ShapeError, sample_at_chord


class ShapeSourceError(LinkError):
    """No shape could be measured at all (the first frame failed)."""


def far_end_extension(start_offset: float, segment_length: float) -> float:
    """How far past a centreline's far end its last point may lie, m. When c_1 is hidden inside
    the start tool (start_offset < 0), the far tool hides the other end too, and from some
    views more of it (its shaft in front of the cable): up to one segment l_s, straight on
    along the end's direction, as a cable leaves a clamp. When the cable's ends show, a quarter
    of l_s covers the thinning's shortening of the end."""
    return segment_length if start_offset < 0 else 0.25 * segment_length


def points_from_centreline(
    path_m: np.ndarray,
    segment_length: float,
    num_points: int,
    start_offset: float,
    end_extension: float,
) -> np.ndarray:
    """(N, 2) points at chord l_s along a measured centreline (M, 2) in m, starting
    `start_offset` m along it (from the visible end of the cable to the clamp point c_1;
    negative when c_1 is hidden inside the tool, behind the visible end: the centreline is then
    extended back along the direction of its first centimetre) and with its far end extended by
    `end_extension` m along its direction over its last centimetre (thinning shortens a
    centreline by about the cable's radius).

    Raises:
        ShapeError: the centreline is too short for N points.
    """
    if start_offset < 0:
        arc = arc_length(path_m)
        ahead = path_m[min(int(np.searchsorted(arc, 0.01)), len(path_m) - 1)] - path_m[0]
        length = np.linalg.norm(ahead)
        if length == 0:
            raise ShapeError("the visible centreline has no length")
        path_m = np.vstack([path_m[0] + start_offset * ahead / length, path_m])
        start_offset = 0.0
    steps = np.linalg.norm(np.diff(path_m, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    if arc[-1] <= start_offset:
        raise ShapeError("the visible centreline is shorter than the start offset")
    k = int(np.searchsorted(arc, start_offset, side="right"))
    fraction = (start_offset - arc[k - 1]) / max(steps[k - 1], 1e-12)
    start = path_m[k - 1] + fraction * (path_m[k] - path_m[k - 1])
    # The far end's direction over its last centimetre: the last pixels of a centreline can
    # turn where blur or noise smeared the cable's end.
    back = int(np.searchsorted(arc, arc[-1] - 0.01, side="right")) - 1
    tail = path_m[-1] - path_m[min(max(back, 0), len(path_m) - 2)]
    end = path_m[-1] + end_extension * tail / max(np.linalg.norm(tail), 1e-12)
    curve = np.vstack([start, path_m[k:], end])
    return sample_at_chord(curve, segment_length, num_points)


@dataclasses.dataclass(frozen=True)
class FrameShape:
    """What the VFP made of one frame: the points (2N,) in m, or why there are none."""

    points: np.ndarray | None
    error: str = ""


class VfpShapeSource(LeafSystem):
    """Runs the VFP on each new ``color_image`` and outputs ``dlo_points`` (2N, m) on the
    calibrated table plane: the centreline from the marked tool, in metres, sampled at chord
    l_s from the clamp point, and ``shape_time`` (1,), when its frame was captured: the
    optional input ``frame_time`` (s on the diagram's clock, a frame source's), or, left
    unconnected, now (a frame rendered at the time it is seen).

    A frame that fails (no frame, no marker, no cable, too short; an empty image means no new
    frame arrived) sets ``shape_valid`` to 0.0 and ``dlo_points`` keeps the last good shape:
    the controller holds still on it. The last good shape and the number of failed frames are
    state, recorded at each control tick; a failure before any good frame raises
    ShapeSourceError.

    .. pydrake_system::

        name: VfpShapeSource
        input_ports:
        - color_image
        - frame_time
        output_ports:
        - dlo_points
        - shape_valid
        - shape_time

    Args:
        calibration: pixels <-> metres on the DLO's plane.
        num_points: N.
        segment_length: l_s, m.
        spacing_px: the VFP mask radius, px (l_s through the calibration).
        start_offset: m from the cable's visible start to c_1 (d/2 for the simulated table
            scene; negative when c_1 is hidden in the tool); the far end may be extended by
            `far_end_extension` of it.
        period: the control period, s: the failed-frame count and last good shape are
            recorded at each tick.
        config: the VFP's settings (None: the defaults).
    """

    def __init__(
        self,
        calibration: PlaneCalibration,
        num_points: int,
        segment_length: float,
        spacing_px: float,
        start_offset: float,
        period: float,
        config: VfpConfig | None = None,
    ):
        super().__init__()
        self._config = VfpConfig() if config is None else config
        self._config.validate()
        self._calibration = calibration
        self._num_points = num_points
        self._segment_length = segment_length
        self._spacing_px = spacing_px
        self._start_offset = start_offset
        self._end_extension = far_end_extension(start_offset, segment_length)
        self._image = self.DeclareAbstractInputPort(
            "color_image", AbstractValue.Make(ImageRgba8U())
        )
        self._frame_shape = self.DeclareCacheEntry(
            "frame_shape",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(FrameShape(None)), calc=self._calc_frame_shape
            ),
            prerequisites_of_calc={self._image.ticket()},
        )
        self._frame_time = self.DeclareVectorInputPort("frame_time", 1)
        # [last good points (2N), 1.0 once a frame was good, failed frames so far, the last
        # good shape's time]
        self._good_index, self._failed_index = 2 * num_points, 2 * num_points + 1
        self._time_index = 2 * num_points + 2
        self._memory_index = self.DeclareDiscreteState(2 * num_points + 3)
        self._last_error_index = self.DeclareAbstractState(AbstractValue.Make(""))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._record)
        shape_tickets = {self._frame_shape.ticket(), self.discrete_state_ticket(self._memory_index)}
        self.DeclareVectorOutputPort(
            "dlo_points", 2 * num_points, self._calc_points, prerequisites_of_calc=shape_tickets
        )
        self.DeclareVectorOutputPort(
            "shape_valid", 1, self._calc_valid, prerequisites_of_calc={self._frame_shape.ticket()}
        )
        self.DeclareVectorOutputPort(
            "shape_time",
            1,
            self._calc_shape_time,
            prerequisites_of_calc=shape_tickets | {self._frame_time.ticket(), self.time_ticket()},
        )

    @property
    def calibration(self) -> PlaneCalibration:
        """Pixels <-> metres on the DLO's plane."""
        return self._calibration

    def failed_frames(self, context) -> int:
        """Frames that gave no shape, counted at control ticks."""
        return int(context.get_discrete_state(self._memory_index).GetAtIndex(self._failed_index))

    def last_error(self, context) -> str:
        """Why the last failed frame gave no shape ("" if none failed)."""
        return context.get_abstract_state(self._last_error_index).get_value()

    def _calc_frame_shape(self, context, value):
        image = self._image.Eval(context)
        if image.width() == 0 or image.height() == 0:
            value.set_value(FrameShape(None, "no frame arrived"))
            return
        bgr = np.ascontiguousarray(image.data[:, :, 2::-1])
        try:
            # The ordered centreline is what is used.
            result = detect(bgr, 2, self._spacing_px, self._config)
            points = points_from_centreline(
                self._calibration.to_metres(result.path_px),
                self._segment_length,
                self._num_points,
                self._start_offset,
                self._end_extension,
            )
        except (VfpError, ShapeError) as error:
            value.set_value(FrameShape(None, f"{type(error).__name__}: {error}"))
        else:
            value.set_value(FrameShape(points.reshape(-1)))

    def _calc_points(self, context, output):
        shape = self._frame_shape.Eval(context)
        if shape.points is not None:
            output.SetFromVector(shape.points)
            return
        memory = context.get_discrete_state(self._memory_index).get_value()
        if memory[self._good_index] < 0.5:
            raise ShapeSourceError(f"the camera's first frame gives no DLO shape: {shape.error}")
        output.SetFromVector(memory[: self._good_index])

    def _calc_valid(self, context, output):
        output.SetAtIndex(0, 0.0 if self._frame_shape.Eval(context).points is None else 1.0)

    def _captured(self, context) -> float:
        """When the current frame was captured, s on the diagram's clock."""
        if self._frame_time.HasValue(context):
            return float(self._frame_time.Eval(context)[0])
        return context.get_time()

    def _calc_shape_time(self, context, output):
        if self._frame_shape.Eval(context).points is not None:
            output.SetAtIndex(0, self._captured(context))
            return
        memory = context.get_discrete_state(self._memory_index).get_value()
        output.SetAtIndex(0, memory[self._time_index])

    def _record(self, context, state):
        shape = self._frame_shape.Eval(context)
        memory = state.get_mutable_discrete_state(self._memory_index)
        if shape.points is not None:
            failed = memory.GetAtIndex(self._failed_index)
            memory.SetFromVector(
                np.concatenate([shape.points, [1.0, failed, self._captured(context)]])
            )
        else:
            memory.SetAtIndex(self._failed_index, memory.GetAtIndex(self._failed_index) + 1.0)
            state.get_mutable_abstract_state(self._last_error_index).set_value(shape.error)
