"""Live frame sources: a video device or stream, an LCM image channel and a RealSense camera,
each read by a background thread that keeps only the newest frame (see
`dlo_drake.perception.frame_sources`)."""

import logging
import math
import threading
import time
import weakref

import cv2
import numpy as np
from pydrake.lcm import DrakeLcm, DrakeLcmInterface

from dlo_drake.perception.frame_source_base import FrameSource, FrameSourceError, open_capture
from dlo_drake.perception.lcm_images import LcmImageError, decode_color_image

_LCM_IDLE_S = 0.001  # The LCM reader's sleep between empty polls, s (its added latency).
_REALSENSE_WAIT_MS = 500  # One wait of the RealSense reader for a frameset, ms.
_CLOSE_TIMEOUT_S = 5.0  # How long close() waits for a reader thread to stop, s.
# An LCM image's header.utime is its capture time on this computer's system clock when it lies
# at most this far before its arrival, s (and _LCM_STAMP_TOLERANCE_S after it); any other stamp is
# on a clock of its sender's, and the arrival is taken as the capture.
_LCM_STAMP_MAX_AGE_S = 10.0
_LCM_STAMP_TOLERANCE_S = 0.05

_log = logging.getLogger("dlo_drake.perception")


class _SourceLost(Exception):
    """A live reader's device stopped delivering frames for good."""


class _LatestFrame:
    """The newest frame a reader thread delivered, and why it stopped (thread-safe)."""

    def __init__(self):
        self._lock = threading.Lock()
        self.arrived = threading.Event()  # Set by the first frame or by a failure.
        self.rgba: np.ndarray | None = None
        self.captured = -math.inf  # time.monotonic() of the capture, s.
        self.count = 0
        self.error: str | None = None

    def put(self, rgba: np.ndarray, captured: float) -> None:
        with self._lock:
            self.rgba, self.captured = rgba, captured
            self.count += 1
        self.arrived.set()

    def fail(self, reason: str) -> None:
        with self._lock:
            self.error = reason
        self.arrived.set()

    def get(self) -> tuple[np.ndarray | None, float, str | None, int]:
        with self._lock:
            return self.rgba, self.captured, self.error, self.count


def _read_frames(reader, latest: _LatestFrame, stop: threading.Event, name: str) -> None:
    """The reader thread: newest frames into `latest` until `stop`; then release the device.
    It holds no reference to the source system, so dropping the system stops it."""
    try:
        while not stop.is_set():
            frame = reader.read()
            if frame is not None:
                latest.put(*frame)
    except _SourceLost as error:
        latest.fail(str(error))
        _log.warning("%s: %s; its frames are empty from now on", name, error)
    except Exception as error:
        latest.fail(f"the reader failed: {type(error).__name__}: {error}")
        _log.warning("%s: the reader failed: %s", name, error)
    finally:
        reader.close()


class _LiveSource(FrameSource):
    """A reader (``read()`` -> (RGBA, capture monotonic time) or None; ``close()``) run on a
    background thread that keeps the newest frame."""

    def __init__(self, name: str, reader, max_age: float, hint: str):
        super().__init__(name, max_age)
        self._reader = reader
        self._hint = hint
        self._latest = _LatestFrame()
        # (frame count, its frame_time): a frame's time on the diagram's clock, fixed when it
        # is first shown, so that every tick shows one frame with one time.
        self._timed: tuple[int, float] = (0, -math.inf)
        self._stop = threading.Event()
        self._thread = threading.Thread(
            target=_read_frames,
            args=(reader, self._latest, self._stop, name),
            name=f"frames from {name}",
            daemon=True,
        )
        self._thread.start()
        self._finalizer = weakref.finalize(self, self._stop.set)

    @property
    def frames_received(self) -> int:
        """Frames the reader delivered so far."""
        return self._latest.count

    @property
    def error(self) -> str | None:
        """Why the reader stopped (the device is gone), or None while it runs."""
        return self._latest.get()[2]

    def _newest(self, context):
        rgba, captured, error, count = self._latest.get()
        if count != self._timed[0]:
            self._timed = (count, context.get_time() - (time.monotonic() - captured))
        return (None if error else rgba), self._timed[1]

    def wait_for_frame(self, timeout: float) -> None:
        self._latest.arrived.wait(timeout)
        error = self._latest.get()[2]
        if error is not None:
            raise FrameSourceError(f"{self.name}: {error}")
        if self._latest.count == 0:
            raise FrameSourceError(f"{self.name}: no frame within {timeout:g} s ({self._hint})")

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(_CLOSE_TIMEOUT_S)


class _CaptureReader:
    def __init__(self, capture: cv2.VideoCapture):
        self._capture = capture

    def read(self):
        ok, bgr = self._capture.read()
        if not ok:
            raise _SourceLost("the device stopped delivering frames (unplugged or closed?)")
        captured = time.monotonic()
        conversion = cv2.COLOR_GRAY2RGBA if bgr.ndim == 2 else cv2.COLOR_BGR2RGBA
        return cv2.cvtColor(bgr, conversion), captured

    def close(self):
        self._capture.release()


class VideoDeviceSource(_LiveSource):
    """A live OpenCV VideoCapture: a camera by index (``0``) or device path
    (``/dev/video0``), or a network stream URL (``rtsp://...``). A failed read means the
    device is gone: empty images from then on (`error` says so).

    Args:
        device: the camera index, device path or stream URL.
        max_age: s.
        width, height: the capture size asked of the camera, px (None: its default).
        fps: the frame rate asked of the camera, Hz (None: its default).
        name: for messages (default ``video:<device>``).
    """

    def __init__(
        self,
        device: int | str,
        max_age: float,
        width: int | None = None,
        height: int | None = None,
        fps: float | None = None,
        name: str | None = None,
    ):
        name = name or f"video:{device}"
        capture = open_capture(device)
        if capture is None:
            what = f"camera {device}" if isinstance(device, int) else str(device)
            raise FrameSourceError(
                f"{name}: cannot open {what} (no such device, it is busy, or it is not a "
                "video device or stream)"
            )
        for prop, value in (
            (cv2.CAP_PROP_FRAME_WIDTH, width),
            (cv2.CAP_PROP_FRAME_HEIGHT, height),
            (cv2.CAP_PROP_FPS, fps),
        ):
            if value is not None:
                capture.set(prop, value)
        super().__init__(name, _CaptureReader(capture), max_age, "is the camera delivering?")


class _LcmReader:
    """Polls an LCM without blocking (pydrake's HandleSubscriptions holds the GIL while it
    waits, so the thread polls with timeout 0 and sleeps _LCM_IDLE_S between empty polls)."""

    def __init__(self, lcm: DrakeLcmInterface, channel: str, name: str):
        self._lcm = lcm
        self._name = name
        self._inbox: list[tuple[bytes, float]] = []
        self._open = True
        self.rejected = 0
        self.unclocked = 0  # Frames whose stamp is not a capture time on this clock.
        self.last_utime: int | None = None
        lcm.Subscribe(channel, self._on_message)

    def _on_message(self, data: bytes) -> None:
        if self._open:
            self._inbox.append((data, time.monotonic(), time.time()))

    def read(self):
        self._lcm.HandleSubscriptions(0)
        if not self._inbox:
            time.sleep(_LCM_IDLE_S)
            return None
        data, arrived, arrived_wall = self._inbox[-1]
        self._inbox.clear()
        try:
            rgba, utime = decode_color_image(data)
        except LcmImageError as error:
            self.rejected += 1
            if self.rejected == 1:
                _log.warning("%s: ignored a message (more are only counted): %s", self._name, error)
            return None
        self.last_utime = utime
        return rgba, arrived - self._stamp_age(utime, arrived_wall)

    def _stamp_age(self, utime: int, arrived_wall: float) -> float:
        """How long before its arrival the frame was captured, s: by its stamp when that is on
        this computer's system clock (µs since the epoch, within the plausible range), else 0
        (said once)."""
        age = arrived_wall - utime * 1e-6
        if -_LCM_STAMP_TOLERANCE_S <= age <= _LCM_STAMP_MAX_AGE_S:
            return max(age, 0.0)
        if not self.unclocked:
            _log.warning(
                "%s: a frame's header.utime is %.3g s before its arrival, not a capture time on "
                "this computer's clock: the arrival is taken as its capture time",
                self._name,
                age,
            )
        self.unclocked += 1
        return 0.0

    def close(self):
        self._open = False
        self._inbox.clear()


class LcmImageSource(_LiveSource):
    """Frames published as lcmt_image_array on an LCM channel (`lcm_images`: JPEG, PNG, zlib or
    raw RGB/BGR/RGBA/BGRA/grey), by a camera driver process or the fake station. The capture time is
    the message's ``header.utime`` when that is one on this computer's system clock (µs since the
    epoch, up to 10 s before the arrival), else its arrival (counted: `unclocked`); a message that
    does not decode is dropped and counted (`rejected`), never raised. Over udpm://, frames above
    208 kB (raw or PNG 640x480) need ``&recv_buf_size=4194304`` in the URL (see `lcm_images`); JPEG
    frames do not.

    Args:
        channel: the LCM channel.
        max_age: s.
        lcm: an LCM URL (a new DrakeLcm on it; None: Drake's default URL), or an LCM instance
            that nothing else handles (e.g. a shared ``memq://`` in one process): the reader
            thread calls its HandleSubscriptions.
        name: for messages (default ``lcm:<channel>``).
    """

    def __init__(
        self,
        channel: str,
        max_age: float,
        lcm: str | DrakeLcmInterface | None = None,
        name: str | None = None,
    ):
        name = name or f"lcm:{channel}"
        if lcm is None or isinstance(lcm, str):
            try:
                lcm = DrakeLcm() if lcm is None else DrakeLcm(lcm)
            except RuntimeError as error:
                raise FrameSourceError(f"{name}: cannot open LCM {lcm!r}: {error}") from None
        self.lcm_url = lcm.get_lcm_url()
        reader = _LcmReader(lcm, channel, name)
        hint = f"is a camera driver or the fake station publishing {channel} on {self.lcm_url}?"
        super().__init__(name, reader, max_age, hint)

    @property
    def rejected(self) -> int:
        """Messages on the channel that did not decode to a colour image."""
        return self._reader.rejected

    @property
    def unclocked(self) -> int:
        """Frames whose header.utime was not a capture time on this computer's clock."""
        return self._reader.unclocked

    @property
    def last_utime(self) -> int | None:
        """The newest decoded message's header.utime (µs, the sender's clock), or None."""
        return self._reader.last_utime


def _import_realsense(name: str):
    try:
        import pyrealsense2
    except ImportError:
        raise FrameSourceError(
            f"{name}: the RealSense SDK (pyrealsense2) is not installed; expected the optional "
            "extra: pip install dlo-drake[realsense]"
        ) from None
    return pyrealsense2


class _RealSenseReader:
    def __init__(self, serial: str | None, width: int, height: int, fps: int, name: str):
        rs = self._rs = _import_realsense(name)
        self._pipeline = rs.pipeline()
        config = rs.config()
        if serial:
            config.enable_device(serial)
        config.enable_stream(rs.stream.color, width, height, rs.format.rgba8, fps)
        try:
            self._pipeline.start(config)
        except RuntimeError as error:
            raise FrameSourceError(
                f"{name}: cannot start the colour stream {width}x{height} at {fps} fps: {error}"
            ) from None

    def read(self):
        ok, frames = self._pipeline.try_wait_for_frames(_REALSENSE_WAIT_MS)
        colour = frames.get_color_frame() if ok else None
        if not colour:
            return None
        rgba = np.asanyarray(colour.get_data()).copy()
        captured = time.monotonic()
        domain = colour.get_frame_timestamp_domain()
        if domain != self._rs.timestamp_domain.hardware_clock:  # ms on the system clock
            captured -= max(0.0, time.time() - colour.get_timestamp() / 1e3)
        return rgba, captured

    def close(self):
        self._pipeline.stop()


class RealSenseSource(_LiveSource):
    """The colour stream of an Intel RealSense camera (pyrealsense2, the optional extra
    ``realsense``). The capture time is the frame's own stamp when it is on the system clock.

    Args:
        serial: the camera's serial number (None: the first camera found).
        max_age: s.
        width, height: the colour stream's size, px (640x480: a D435's 1.9 mm/px at 1 m).
        fps: its frame rate, Hz (6, 15, 30 or 60 on a D435).
        name: for messages (default ``realsense[:<serial>]``).
    """

    def __init__(
        self,
        serial: str | None,
        max_age: float,
        width: int = 640,
        height: int = 480,
        fps: int = 30,
        name: str | None = None,
    ):
        name = name or ("realsense" + (f":{serial}" if serial else ""))
        reader = _RealSenseReader(serial, width, height, fps, name)
        super().__init__(name, reader, max_age, "is the camera streaming?")
