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
  is captured when it arrives (time.monotonic), or at its own system-clock stamp (a RealSense
  frame's, an LCM image's ``header.utime``), put on the diagram's clock as
  t - (now - capture) when it is first shown, and keeps that time: with a simulator paced at
  real time, ``max_age`` is the frame's age in wall-clock seconds. `close()` (or a ``with``
  block) stops the thread and releases the device; `wait_for_frame` blocks until the first
  frame.

`open_frame_source(uri, ...)` makes a source from a string such as ``video:0``,
``folder:/data/frames?fps=10``, ``lcm:DLO_CAMERA`` or ``realsense:SERIAL`` (see its
docstring); user mistakes raise `FrameSourceError` with one line naming the URI. RealSense
needs the optional extra (``pip install dlo-drake[realsense]``), imported only when used.
"""

import math
import re

import cv2
import numpy as np

from dlo_drake.perception.frame_source_base import FrameSource, FrameSourceError, check_positive
from dlo_drake.perception.frame_sources_live import (
    LcmImageSource,
    RealSenseSource,
    VideoDeviceSource,
)
from dlo_drake.perception.frame_sources_playback import (
    IMAGE_SUFFIXES,
    ImageFolderSource,
    VideoFileSource,
)

__all__ = [
    "IMAGE_SUFFIXES",
    "FrameSource",
    "FrameSourceError",
    "ImageFolderSource",
    "LcmImageSource",
    "RealSenseSource",
    "VideoDeviceSource",
    "VideoFileSource",
    "open_frame_source",
    "read_frame",
]

_EXPECTED_URIS = (
    "video:INDEX, video:/dev/videoN, video:FILE, video:URL, folder:DIR, lcm:CHANNEL, "
    "realsense or realsense:SERIAL (options after '?', e.g. folder:DIR?fps=10&loop=true)"
)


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
    check_positive(name, "period", period)
    check_positive(name, "max_age", max_age)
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
