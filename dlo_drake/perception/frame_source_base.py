"""The base of the camera frame sources: `FrameSource` (the ``color_image`` and ``frame_time``
outputs every source shares, see `dlo_drake.perception.frame_sources`), `FrameSourceError`
and the checks and OpenCV capture opener the playback and live sources share."""

import math

import cv2
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import Context, LeafSystem, ValueProducer
from pydrake.systems.sensors import ImageRgba8U

from dlo_drake.errors import UserError


class FrameSourceError(UserError):
    """A frame source cannot be made or gives no frame (the message names the source)."""


class FrameSource(LeafSystem):
    """The outputs every frame source shares (see `dlo_drake.perception.frame_sources`).

    .. pydrake_system::

        name: FrameSource
        output_ports:
        - color_image
        - frame_time

    Subclasses implement `_newest(context)`: (the newest RGBA frame or None, its capture time
    on the diagram's clock, s, or -inf).

    Args:
        name: the source as the user wrote it (its URI), for messages.
        max_age: a frame older than this is not shown, s (> 0).
    """

    def __init__(self, name: str, max_age: float):
        super().__init__()
        check_positive(name, "max_age", max_age)
        self.name = name
        self.max_age = float(max_age)
        self._frame = self.DeclareCacheEntry(
            "the newest frame and its capture time",
            ValueProducer(
                allocate=lambda: AbstractValue.Make((None, -math.inf)), calc=self._calc_frame
            ),
            {self.time_ticket()},
        )
        self.DeclareAbstractOutputPort(
            "color_image",
            lambda: AbstractValue.Make(ImageRgba8U()),
            self._calc_image,
            prerequisites_of_calc={self._frame.ticket()},
        )
        self.DeclareVectorOutputPort(
            "frame_time",
            1,
            lambda context, output: output.SetAtIndex(0, self._frame.Eval(context)[1]),
            prerequisites_of_calc={self._frame.ticket()},
        )

    def _newest(self, context: Context) -> tuple[np.ndarray | None, float]:
        raise NotImplementedError

    def _calc_frame(self, context, value):
        rgba, frame_time = self._newest(context)
        if rgba is not None and context.get_time() - frame_time > self.max_age:
            rgba = None
        value.set_value((rgba, frame_time))

    def _calc_image(self, context, output):
        rgba = self._frame.Eval(context)[0]
        image = output.get_mutable_value()
        if rgba is None:
            image.resize(0, 0)
            return
        image.resize(rgba.shape[1], rgba.shape[0])
        image.mutable_data[:] = rgba

    def wait_for_frame(self, timeout: float) -> None:
        """Block (wall clock) until the source has a frame: at once for playback.

        Raises:
            FrameSourceError: no frame within `timeout` s, or the device failed.
        """

    def close(self) -> None:
        """Stop reading and release the device or file (idempotent)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()


def check_positive(name: str, field: str, value) -> None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not (ok and math.isfinite(value) and value > 0):
        raise FrameSourceError(f"{name}: {field} {value!r}; expected a number of seconds > 0")


def open_capture(target: int | str) -> cv2.VideoCapture | None:
    """An opened cv2.VideoCapture, or None; OpenCV's own warnings are not printed."""
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)
    try:
        capture = cv2.VideoCapture(target)
    finally:
        cv2.utils.logging.setLogLevel(level)
    if not capture.isOpened():
        capture.release()
        return None
    return capture
