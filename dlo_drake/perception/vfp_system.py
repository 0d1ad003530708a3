"""The VFP as a Drake system: camera frames in, DLO points in metres out."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from dlo_drake.perception.calibration import PlaneCalibration
from dlo_drake.perception.vfp import VfpError, detect
from dlo_drake.shapes import ShapeError, sample_at_chord


class ShapeSourceError(RuntimeError):
    """No shape could be measured at all (the first frame failed)."""


def points_from_centreline(
    path_m: np.ndarray,
    segment_length: float,
    num_points: int,
    start_offset: float,
    end_extension: float,
) -> np.ndarray:
    """(N, 2) points at chord l_s along a measured centreline (M, 2) in m, starting
    `start_offset` m along it (from the visible end of the cable to the clamp point c_1) and
    with its far end extended by `end_extension` m along its last direction (thinning shortens
    a centreline by about the cable's radius).

    Raises:
        ShapeError: the centreline is too short for N points.
    """
    steps = np.linalg.norm(np.diff(path_m, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    if arc[-1] <= start_offset:
        raise ShapeError("the visible centreline is shorter than the start offset")
    k = int(np.searchsorted(arc, start_offset, side="right"))
    fraction = (start_offset - arc[k - 1]) / max(steps[k - 1], 1e-12)
    start = path_m[k - 1] + fraction * (path_m[k] - path_m[k - 1])
    tail = path_m[-1] - path_m[-2]
    end = path_m[-1] + end_extension * tail / max(np.linalg.norm(tail), 1e-12)
    curve = np.vstack([start, path_m[k:], end])
    return sample_at_chord(curve, segment_length, num_points)


class VfpShapeSource(LeafSystem):
    """Runs the VFP on each new ``color_image`` and outputs ``dlo_points`` (2N, m) on the
    calibrated table plane: the centreline from the marked tool, in metres, sampled at chord
    l_s from the clamp point. A frame that fails (no marker, no cable, too short) keeps the last
    good points and is counted in `failures`; a failure before any good frame raises
    ShapeSourceError.

    .. pydrake_system::

        name: VfpShapeSource
        input_ports:
        - color_image
        output_ports:
        - dlo_points

    Args:
        calibration: pixels <-> metres on the DLO's plane.
        num_points: N.
        segment_length: l_s, m.
        spacing_px: the VFP mask radius, px (l_s through the calibration).
        start_offset: m from the cable's visible start to c_1 (d/2 for the simulated scene).
        end_extension: m the far end of the centreline is extended (about d/2).
    """

    def __init__(
        self,
        calibration: PlaneCalibration,
        num_points: int,
        segment_length: float,
        spacing_px: float,
        start_offset: float,
        end_extension: float,
    ):
        super().__init__()
        self._calibration = calibration
        self._num_points = num_points
        self._segment_length = segment_length
        self._spacing_px = spacing_px
        self._start_offset = start_offset
        self._end_extension = end_extension
        self._last_good: np.ndarray | None = None
        self.failures = 0
        self._image = self.DeclareAbstractInputPort(
            "color_image", AbstractValue.Make(ImageRgba8U())
        )
        self.DeclareVectorOutputPort(
            "dlo_points", 2 * num_points, self._calc, prerequisites_of_calc={self._image.ticket()}
        )

    def _calc(self, context, output):
        rgba = self._image.Eval(context).data
        bgr = np.ascontiguousarray(rgba[:, :, 2::-1])
        try:
            result = detect(bgr, 2, self._spacing_px)  # The ordered centreline is what is used.
            points = points_from_centreline(
                self._calibration.to_metres(result.path_px),
                self._segment_length,
                self._num_points,
                self._start_offset,
                self._end_extension,
            )
        except (VfpError, ShapeError) as error:
            if self._last_good is None:
                raise ShapeSourceError(
                    f"the camera's first frame gives no DLO shape: {error}"
                ) from None
            self.failures += 1
        else:
            self._last_good = points.reshape(-1)
        output.SetFromVector(self._last_good)
