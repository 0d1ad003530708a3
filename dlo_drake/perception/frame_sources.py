"""Real camera frame sources for the VFP: Drake systems whose ``color_image`` is the latest frame
of a video device or file, a folder of images, an LCM channel or a RealSense camera.

Every source outputs

- ``color_image`` (ImageRgba8U): the newest frame at the evaluation time, or an EMPTY image
  (width = height = 0) when there is none: before the first frame, after the end of a file,
  when the device is gone, or when the newest frame is older than ``max_age`` (s). An empty
  image means "no frame": the VFP stage holds its last points and the controller holds.
- ``frame_time`` (1,): the capture time of the newest frame the source has (shown or too old),
  s on the diagram's clock, so that its age is t - frame_time; -inf before the first frame.

Two kinds:

- Playback (`ImageFolderSource`, `VideoFileSource`): frame k is shown for t in [k T, (k+1) T),
  T = the frame period (one control period by default, or 1 / fps), captured at t = k T. The
  frame depends on t alone (a video is read forward, reopened when t goes back). At the end
  the image is empty from then on, or with ``loop`` the frames start again.
- Live (`VideoDeviceSource`, `LcmImageSource`, `RealSenseSource`): a background thread reads
  the device and keeps only the newest frame, so the diagram never waits for a camera. A frame
  is captured when it arrives (time.monotonic; a RealSense frame's own system-clock stamp),
  put on the diagram's clock as t - (now - arrival): with a simulator paced at real time,
  ``max_age`` is the frame's age in wall-clock seconds. `close()` (or a ``with`` block) stops
  the thread and releases the device; `wait_for_frame` blocks until the first frame.

`open_frame_source(uri, ...)` makes a source from a string such as ``video:0``,
``folder:/data/frames?fps=10``, ``lcm:DLO_CAMERA`` or ``realsense:SERIAL`` (see its
docstring); user mistakes raise `FrameSourceError` with one line naming the URI. RealSense
needs the optional extra (``pip install dlo-drake[realsense]``), imported only when used.
"""

import logging
import math
import re
import threading
import time
import weakref
from pathlib import Path

import cv2
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcm, DrakeLcmInterface
from pydrake.systems.framework import Context, LeafSystem, ValueProducer
from pydrake.systems.sensors import ImageRgba8U

from dlo_drake.errors import UserError
from dlo_drake.perception.lcm_images import LcmImageError, decode_color_image

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp", ".ppm", ".pgm")
_LCM_IDLE_S = 0.001  # The LCM reader's sleep between empty polls, s (its added latency).
_REALSENSE_WAIT_MS = 500  # One wait of the RealSense reader for a frameset, ms.
_CLOSE_TIMEOUT_S = 5.0  # How long close() waits for a reader thread to stop, s.
_EXPECTED_URIS = (
    "video:INDEX, video:/dev/videoN, video:FILE, video:URL, folder:DIR, lcm:CHANNEL, "
    "realsense or realsense:SERIAL (options after '?', e.g. folder:DIR?fps=10&loop=true)"
)

_log = logging.getLogger("dlo_drake.perception")


class FrameSourceError(UserError):
    """A frame source cannot be made or gives no frame (the message names the source)."""


class _SourceLost(Exception):
    """A live reader's device stopped delivering frames for good."""


class FrameSource(LeafSystem):
    """The outputs every frame source shares (see the module docstring).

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
        _check_positive(name, "max_age", max_age)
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


def read_frame(source: FrameSource, timeout: float) -> np.ndarray:
    """One frame of `source` as a BGR uint8 image: a playback source's first, a live source's
    newest once one has arrived within `timeout` s.

    Raises:
        FrameSourceError: no frame.
    """
    source.wait_for_frame(timeout)
    context = source.CreateDefaultContext()
    image = source.GetOutputPort("color_image").Eval(context)
    if image.width() == 0:
        raise FrameSourceError(f"{source.name}: no frame to read")
    return cv2.cvtColor(image.data, cv2.COLOR_RGBA2BGR)


# Playback.


class _PlaybackSource(FrameSource):
    """Frame k = floor(t / frame_period) of a sequence, captured at k * frame_period."""

    def __init__(self, name: str, frame_period: float, loop: bool, max_age: float):
        super().__init__(name, max_age)
        _check_positive(name, "the frame period", frame_period)
        if max_age < frame_period:
            raise FrameSourceError(
                f"{name}: max_age {max_age:g} s is shorter than the frame period "
                f"{frame_period:g} s (every frame would go stale before the next); expected "
                "max_age >= frame period"
            )
        self.frame_period = float(frame_period)
        self.loop = loop
        self._cached: tuple[int, np.ndarray | None] | None = None

    @property
    def frame_count(self) -> int | None:
        """How many frames the sequence holds (None while not yet known)."""
        raise NotImplementedError

    def _read(self, index: int) -> np.ndarray | None:
        """Frame `index` as RGBA; None if it is unreadable or past the end (which then sets
        frame_count)."""
        raise NotImplementedError

    def _newest(self, context):
        slot = math.floor(context.get_time() / self.frame_period + 1e-9)
        if slot < 0:
            return None, -math.inf
        for _ in range(2):  # Twice: a video's end may be found by this very read.
            count = self.frame_count
            index = slot
            if count is not None and slot >= count:
                if not self.loop or count == 0:
                    return None, (count - 1) * self.frame_period if count else -math.inf
                index = slot % count
            if self._cached is None or self._cached[0] != index:
                self._cached = (index, self._read(index))
            rgba = self._cached[1]
            if rgba is not None or self.frame_count is None or index < self.frame_count:
                return rgba, slot * self.frame_period
            self._cached = None
        return None, -math.inf


class ImageFolderSource(_PlaybackSource):
    """The images of a folder in natural order (frame_2 before frame_10), one per frame
    period. An unreadable file gives an empty image for its period (with a warning).

    Args:
        folder: the directory; files with the suffixes in IMAGE_SUFFIXES are frames.
        frame_period: s per frame.
        loop: start again after the last frame (else: empty images from then on).
        max_age: s, >= frame_period.
        name: for messages (default ``folder:<folder>``).
    """

    def __init__(
        self, folder, frame_period: float, loop: bool, max_age: float, name: str | None = None
    ):
        folder = Path(folder)
        name = name or f"folder:{folder}"
        if not folder.is_dir():
            raise FrameSourceError(f"{name}: no such directory {folder}")
        self.files = sorted(
            (p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES),
            key=lambda p: _natural_key(p.name),
        )
        if not self.files:
            raise FrameSourceError(
                f"{name}: no image files in {folder}; expected {', '.join(IMAGE_SUFFIXES)}"
            )
        super().__init__(name, frame_period, loop, max_age)
        self._warned: set[Path] = set()

    @property
    def frame_count(self) -> int:
        return len(self.files)

    def _read(self, index):
        path = self.files[index]
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            if path not in self._warned:
                self._warned.add(path)
                _log.warning("%s: cannot read %s as an image; its frame is empty", self.name, path)
            return None
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGBA)


class VideoFileSource(_PlaybackSource):
    """The frames of a video file (any container and codec OpenCV's FFmpeg reads), one per
    frame period (not at the file's own rate unless frame_period = 1 / `file_fps`).

    Args:
        path: the video file.
        frame_period: s per frame.
        loop: start again after the last frame (else: empty images from then on).
        max_age: s, >= frame_period.
        name: for messages (default ``video:<path>``).
    """

    def __init__(
        self, path, frame_period: float, loop: bool, max_age: float, name: str | None = None
    ):
        self.path = Path(path)
        name = name or f"video:{self.path}"
        if not self.path.is_file():
            raise FrameSourceError(f"{name}: no such video file {self.path}")
        self._capture = _open_capture(str(self.path))
        if self._capture is None:
            raise FrameSourceError(f"{name}: OpenCV cannot read {self.path} as a video")
        self.file_fps = float(self._capture.get(cv2.CAP_PROP_FPS))  # The file's own rate, Hz.
        super().__init__(name, frame_period, loop, max_age)
        self._next = 0  # The index of the frame the capture reads next.
        self._count: int | None = None
        self._lock = threading.Lock()

    @property
    def frame_count(self) -> int | None:
        return self._count

    def _read(self, index):
        with self._lock:
            if self._capture is None:
                raise FrameSourceError(f"{self.name}: the source is closed")
            if index < self._next:
                self._capture.release()
                self._capture = _open_capture(str(self.path))
                self._next = 0
            while self._next < index:
                if not self._capture.grab():
                    self._count = self._next
                    return None
                self._next += 1
            ok, bgr = self._capture.read()
            if not ok:
                self._count = self._next
                return None
            self._next += 1
            return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGBA)

    def close(self):
        with self._lock:
            if self._capture is not None:
                self._capture.release()
                self._capture = None


# Live sources.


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

    def get(self) -> tuple[np.ndarray | None, float, str | None]:
        with self._lock:
            return self.rgba, self.captured, self.error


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
        rgba, captured, error = self._latest.get()
        frame_time = context.get_time() - (time.monotonic() - captured)
        return (None if error else rgba), frame_time

    def wait_for_frame(self, timeout: float) -> None:
        self._latest.arrived.wait(timeout)
        _, _, error = self._latest.get()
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
        capture = _open_capture(device)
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
        self.last_utime: int | None = None
        lcm.Subscribe(channel, self._on_message)

    def _on_message(self, data: bytes) -> None:
        if self._open:
            self._inbox.append((data, time.monotonic()))

    def read(self):
        self._lcm.HandleSubscriptions(0)
        if not self._inbox:
            time.sleep(_LCM_IDLE_S)
            return None
        data, arrived = self._inbox[-1]
        self._inbox.clear()
        try:
            rgba, utime = decode_color_image(data)
        except LcmImageError as error:
            self.rejected += 1
            if self.rejected == 1:
                _log.warning("%s: ignored a message (more are only counted): %s", self._name, error)
            return None
        self.last_utime = utime
        return rgba, arrived

    def close(self):
        self._open = False
        self._inbox.clear()


class LcmImageSource(_LiveSource):
    """Frames published as lcmt_image_array on an LCM channel (`lcm_images`: JPEG, PNG, zlib or
    raw RGB/BGR/RGBA/BGRA/grey), by a camera driver process or the fake station. The capture
    time is the message's arrival; a message that does not decode is dropped and counted
    (`rejected`), never raised. Over udpm://, frames above 208 kB (raw or PNG 640x480) need
    ``&recv_buf_size=4194304`` in the URL (see `lcm_images`); JPEG frames do not.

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


# URIs.


def open_frame_source(
    uri: str, *, period: float, max_age: float, lcm_url: str | None = None
) -> FrameSource:
    """The frame source a URI names.

    - ``video:INDEX`` (a camera, e.g. ``video:0``), ``video:/dev/videoN``, ``video:URL`` (a
      stream, ``rtsp://...``; no options): live, options ``width``, ``height`` (px), ``fps``.
    - ``video:FILE`` (e.g. ``video:/data/cable.mp4``): playback, options ``fps`` (frames per
      second of the diagram's clock; default one frame per `period`) and ``loop``
      (true/false, default false: empty images after the last frame).
    - ``folder:DIR``: the images in DIR in natural order; playback, options ``fps``, ``loop``.
    - ``lcm:CHANNEL``: lcmt_image_array messages on `lcm_url` (None: Drake's default).
    - ``realsense`` or ``realsense:SERIAL``: options ``width``, ``height``, ``fps``.

    Options follow a ``?``, joined by ``&``: ``folder:/data/run3?fps=10&loop=true``.

    Args:
        uri: as above.
        period: the control period, s (a playback source's default frame period).
        max_age: a frame older than this is not shown, s.
        lcm_url: the LCM URL of ``lcm:`` sources.

    Raises:
        FrameSourceError: one line naming the URI and what was expected.
    """
    if not isinstance(uri, str):
        raise FrameSourceError(f"frame source {uri!r}: expected a string, {_EXPECTED_URIS}")
    name = f"frame source {uri!r}"
    _check_positive(name, "period", period)
    _check_positive(name, "max_age", max_age)
    text = uri.strip()
    kind = re.match(r"[^:?]*", text).group()
    rest = text[len(kind) :]
    colon = rest.startswith(":")
    rest = rest[1:] if colon else rest
    if kind == "video" and "://" in rest:  # A stream URL keeps its own '?' query.
        return VideoDeviceSource(rest, max_age, name=name)
    argument, _, query = rest.partition("?")
    if kind == "video":
        if not argument:
            raise FrameSourceError(f"{name}: expected video:INDEX, video:/dev/videoN or video:FILE")
        if argument.isdigit() or argument.startswith("/dev/"):
            options = _options(name, query, {"width": int, "height": int, "fps": float})
            device = int(argument) if argument.isdigit() else argument
            return VideoDeviceSource(device, max_age, **options, name=name)
        options = _options(name, query, {"fps": float, "loop": bool})
        frame_period = 1.0 / options["fps"] if "fps" in options else period
        loop = options.get("loop", False)
        return VideoFileSource(argument, frame_period, loop, max_age, name)
    if kind == "folder":
        if not argument:
            raise FrameSourceError(f"{name}: expected folder:DIR, a directory of images")
        options = _options(name, query, {"fps": float, "loop": bool})
        frame_period = 1.0 / options["fps"] if "fps" in options else period
        loop = options.get("loop", False)
        return ImageFolderSource(argument, frame_period, loop, max_age, name)
    if kind == "lcm":
        if not argument or re.search(r"\s", argument):
            raise FrameSourceError(f"{name}: expected lcm:CHANNEL, a channel name without spaces")
        _options(name, query, {})
        return LcmImageSource(argument, max_age, lcm_url, name=name)
    if kind == "realsense":
        if colon and not argument:
            raise FrameSourceError(f"{name}: expected realsense or realsense:SERIAL")
        options = _options(name, query, {"width": int, "height": int, "fps": int})
        return RealSenseSource(argument or None, max_age, **options, name=name)
    raise FrameSourceError(f"{name}: unknown kind {kind!r}; expected {_EXPECTED_URIS}")


def _options(name: str, query: str, allowed: dict[str, type]) -> dict:
    """``key=value&...`` parsed by the types in `allowed` (int and float: > 0)."""
    options = {}
    for item in filter(None, query.split("&")):
        key, equals, text = item.partition("=")
        if key not in allowed:
            expected = ", ".join(allowed) if allowed else "none"
            raise FrameSourceError(f"{name}: unknown option {key!r}; expected options: {expected}")
        kind = allowed[key]
        if kind is bool:
            value = {"true": True, "1": True, "false": False, "0": False}.get(text.lower())
            if value is None or not equals:
                raise FrameSourceError(f"{name}: option {key}={text!r}; expected true or false")
        else:
            try:
                value = kind(text)
            except ValueError:
                value = None
            if value is None or not (math.isfinite(value) and value > 0):
                what = "an integer > 0" if kind is int else "a number > 0"
                raise FrameSourceError(f"{name}: option {key}={text!r}; expected {what}")
        options[key] = value
    return options


def _check_positive(name: str, field: str, value) -> None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not (ok and math.isfinite(value) and value > 0):
        raise FrameSourceError(f"{name}: {field} {value!r}; expected a number of seconds > 0")


def _natural_key(text: str):
    """Sort key comparing digit runs as numbers: frame_2 < frame_10."""
    parts = re.split(r"(\d+)", text)
    return [(0, int(part), "") if part.isdigit() else (1, 0, part) for part in parts]


def _open_capture(target: int | str) -> cv2.VideoCapture | None:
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
