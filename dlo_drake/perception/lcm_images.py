"""Camera frames over LCM as drake.lcmt_image_array: encode, decode, and a publisher system.

A message carries one colour image (the first colour or grey image of an array is the one read),
with ``header.utime`` the capture time (µs, on the sender's clock) and ``header.frame_name``.
Payloads, by ``compression_method``:

- JPEG or PNG: a standard image file (``pixel_format`` RGB as written here; on reading, any
  colour or grey format is accepted, since a file decodes to true colours whatever the field).
- NOT_COMPRESSED (raw) or ZLIB: rows of RGB, BGR, RGBA, BGRA or GRAY 8-bit pixels,
  ``row_stride`` bytes apart (zlib: deflated first).

Sizes of a 640x480 frame: JPEG (quality 90) about 27 kB, PNG or zlib about 0.47 MB, raw 0.92 MB.
Over UDP multicast a message larger than the socket's receive buffer (Linux's default is
208 kB) is dropped whole: send JPEG, or add ``&recv_buf_size=4194304`` to the receiver's
``udpm://`` URL (at most net.core.rmem_max).

These are the messages Drake's ``ImageToLcmImageArrayT`` sends and ``LcmImageArrayToImages``
reads; decoding is done here (OpenCV, zlib) instead because that system aborts the process on a
BGR or grey payload and gives an empty image without a reason on a corrupt one, while a camera
driver process may send any of them: here each problem is an `LcmImageError` that says what is
wrong, and the caller decides (the LCM frame source drops the message).
"""

import zlib

import cv2
import numpy as np
from drake import lcmt_image, lcmt_image_array
from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcmInterface
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from dlo_drake.errors import LinkError

COMPRESSIONS = ("jpeg", "png", "zlib", "raw")
CHANNEL_ORDERS = ("bgr", "rgb", "bgra", "rgba")

_PIXEL_FORMATS = {
    "rgb": lcmt_image.PIXEL_FORMAT_RGB,
    "bgr": lcmt_image.PIXEL_FORMAT_BGR,
    "rgba": lcmt_image.PIXEL_FORMAT_RGBA,
    "bgra": lcmt_image.PIXEL_FORMAT_BGRA,
}
# Pixel format -> (channels, the cv2 conversion of such pixels to RGBA, or None: already RGBA).
_TO_RGBA = {
    lcmt_image.PIXEL_FORMAT_RGB: (3, cv2.COLOR_RGB2RGBA),
    lcmt_image.PIXEL_FORMAT_BGR: (3, cv2.COLOR_BGR2RGBA),
    lcmt_image.PIXEL_FORMAT_RGBA: (4, None),
    lcmt_image.PIXEL_FORMAT_BGRA: (4, cv2.COLOR_BGRA2RGBA),
    lcmt_image.PIXEL_FORMAT_GRAY: (1, cv2.COLOR_GRAY2RGBA),
}
# What cv2.imdecode returns (by channel count: grey, BGR, BGRA) -> RGBA.
_DECODED_TO_RGBA = {1: cv2.COLOR_GRAY2RGBA, 3: cv2.COLOR_BGR2RGBA, 4: cv2.COLOR_BGRA2RGBA}
_ZLIB_LEVEL = 1  # Fastest deflate: a camera stream favours latency over bytes.


class LcmImageError(LinkError):
    """An lcmt_image_array message that holds no usable colour image (the message says why)."""


def encode_image_array(
    image: np.ndarray,
    utime: int,
    *,
    order: str = "bgr",
    compression: str = "jpeg",
    quality: int = 90,
    frame_name: str = "color",
) -> bytes:
    """One colour frame as an encoded lcmt_image_array message.

    Args:
        image: `(H, W, 3)` or `(H, W, 4)` uint8 pixels, channels in `order`.
        utime: the capture time, µs.
        order: the channel order of `image`: "bgr" (OpenCV's), "rgb", "bgra" or "rgba" (Drake's
            ImageRgba8U).
        compression: "jpeg" (lossy, `quality`), "png", "zlib" or "raw" (the pixels as given,
            in `order`). JPEG and PNG drop an alpha channel.
        quality: JPEG quality 1..100.
        frame_name: the header's frame name.

    Raises:
        ValueError: a bad argument (named).
    """
    if order not in CHANNEL_ORDERS:
        raise ValueError(f"order must be one of {', '.join(CHANNEL_ORDERS)}, got {order!r}")
    if compression not in COMPRESSIONS:
        raise ValueError(
            f"compression must be one of {', '.join(COMPRESSIONS)}, got {compression!r}"
        )
    channels = len(order)
    if not (
        isinstance(image, np.ndarray)
        and image.dtype == np.uint8
        and image.ndim == 3
        and image.shape[2] == channels
        and min(image.shape[:2]) > 0
    ):
        shape = getattr(image, "shape", None)
        raise ValueError(f"image must be (H, W, {channels}) uint8 for order {order!r}, got {shape}")
    if isinstance(quality, bool) or not isinstance(quality, int) or not 1 <= quality <= 100:
        raise ValueError(f"quality must be an integer in 1..100, got {quality!r}")
    height, width = image.shape[:2]
    lcm_image = lcmt_image()
    lcm_image.header.utime = int(utime)
    lcm_image.header.frame_name = frame_name
    lcm_image.width, lcm_image.height = width, height
    lcm_image.channel_type = lcmt_image.CHANNEL_TYPE_UINT8
    lcm_image.bigendian = False
    if compression in ("jpeg", "png"):
        conversions = {"bgr": None, "rgb": cv2.COLOR_RGB2BGR, "bgra": cv2.COLOR_BGRA2BGR}
        conversion = conversions.get(order, cv2.COLOR_RGBA2BGR)
        bgr = image if conversion is None else cv2.cvtColor(image, conversion)
        if compression == "jpeg":
            ok, encoded = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, quality])
            lcm_image.compression_method = lcmt_image.COMPRESSION_METHOD_JPEG
        else:
            ok, encoded = cv2.imencode(".png", bgr, [cv2.IMWRITE_PNG_COMPRESSION, 1])
            lcm_image.compression_method = lcmt_image.COMPRESSION_METHOD_PNG
        if not ok:
            raise ValueError(f"OpenCV could not encode the {width}x{height} frame as {compression}")
        data = encoded.tobytes()
        lcm_image.pixel_format = lcmt_image.PIXEL_FORMAT_RGB
        lcm_image.row_stride = 3 * width
    else:
        data = np.ascontiguousarray(image).tobytes()
        if compression == "zlib":
            data = zlib.compress(data, _ZLIB_LEVEL)
            lcm_image.compression_method = lcmt_image.COMPRESSION_METHOD_ZLIB
        else:
            lcm_image.compression_method = lcmt_image.COMPRESSION_METHOD_NOT_COMPRESSED
        lcm_image.pixel_format = _PIXEL_FORMATS[order]
        lcm_image.row_stride = channels * width
    lcm_image.data = data
    lcm_image.size = len(data)
    message = lcmt_image_array()
    message.header.utime = int(utime)
    message.header.frame_name = frame_name
    message.num_images = 1
    message.images = [lcm_image]
    return message.encode()


def decode_color_image(data: bytes) -> tuple[np.ndarray, int]:
    """The first colour (or grey) image of an encoded lcmt_image_array message.

    Returns:
        (`(H, W, 4)` uint8 RGBA pixels, the image's ``header.utime`` in µs).

    Raises:
        LcmImageError: the bytes are not an lcmt_image_array, it holds no colour image, or the
            image's fields or payload are inconsistent (the message says which).
    """
    try:
        message = lcmt_image_array.decode(data)
    except Exception as error:
        raise LcmImageError(f"not an lcmt_image_array message: {error}") from None
    colour = [image for image in message.images if image.pixel_format in _TO_RGBA]
    if not colour:
        formats = sorted({image.pixel_format for image in message.images})
        raise LcmImageError(
            f"no colour or grey image among its {len(message.images)} (pixel formats {formats})"
        )
    image = colour[0]
    width, height = image.width, image.height
    if width <= 0 or height <= 0:
        raise LcmImageError(f"image size {width}x{height}, expected positive")
    if image.channel_type != lcmt_image.CHANNEL_TYPE_UINT8:
        raise LcmImageError(f"channel_type {image.channel_type}, expected UINT8 (8-bit pixels)")
    method = image.compression_method
    if method in (lcmt_image.COMPRESSION_METHOD_JPEG, lcmt_image.COMPRESSION_METHOD_PNG):
        decoded = cv2.imdecode(np.frombuffer(image.data, np.uint8), cv2.IMREAD_UNCHANGED)
        kind = "JPEG" if method == lcmt_image.COMPRESSION_METHOD_JPEG else "PNG"
        if decoded is None or decoded.dtype != np.uint8:
            raise LcmImageError(f"the {kind} payload does not decode to an 8-bit image")
        if decoded.shape[:2] != (height, width):
            raise LcmImageError(
                f"the {kind} payload is {decoded.shape[1]}x{decoded.shape[0]}, "
                f"the header says {width}x{height}"
            )
        channels = 1 if decoded.ndim == 2 else decoded.shape[2]
        return cv2.cvtColor(decoded, _DECODED_TO_RGBA[channels]), image.header.utime
    if method == lcmt_image.COMPRESSION_METHOD_ZLIB:
        try:
            pixels = zlib.decompress(image.data)
        except zlib.error as error:
            raise LcmImageError(f"the zlib payload does not inflate: {error}") from None
    elif method == lcmt_image.COMPRESSION_METHOD_NOT_COMPRESSED:
        pixels = image.data
    else:
        raise LcmImageError(
            f"compression_method {method}, expected NOT_COMPRESSED, ZLIB, JPEG or PNG"
        )
    channels, conversion = _TO_RGBA[image.pixel_format]
    row_bytes = channels * width
    if image.row_stride < row_bytes:
        raise LcmImageError(f"row_stride {image.row_stride} < {row_bytes} bytes of a row")
    needed = image.row_stride * (height - 1) + row_bytes
    if len(pixels) < needed:
        raise LcmImageError(f"{len(pixels)} bytes of pixels, {width}x{height} needs {needed}")
    rows = np.lib.stride_tricks.as_strided(
        np.frombuffer(pixels, np.uint8),
        shape=(height, row_bytes),
        strides=(image.row_stride, 1),
        writeable=False,
    )
    pixels_hwc = rows.reshape(height, width, channels)
    if conversion is None:
        return pixels_hwc.copy(), image.header.utime
    return cv2.cvtColor(pixels_hwc, conversion), image.header.utime


class ImageArrayPublisher(LeafSystem):
    """Publishes ``color_image`` (ImageRgba8U) as lcmt_image_array on a channel every
    ``period`` s, stamped with the diagram's time (µs); an empty image is not sent. The camera
    side of an LCM frame source: e.g. the fake station's rendered camera.

    .. pydrake_system::

        name: ImageArrayPublisher
        input_ports:
        - color_image

    Args:
        lcm: the LCM to publish on.
        channel: the channel name (e.g. DLO_CAMERA).
        period: s.
        compression: see `encode_image_array`.
        quality: JPEG quality 1..100.
    """

    def __init__(
        self,
        lcm: DrakeLcmInterface,
        channel: str,
        period: float,
        compression: str = "jpeg",
        quality: int = 90,
    ):
        super().__init__()
        if compression not in COMPRESSIONS:
            raise ValueError(
                f"compression must be one of {', '.join(COMPRESSIONS)}, got {compression!r}"
            )
        self._lcm = lcm
        self._channel = channel
        self._compression = compression
        self._quality = quality
        self._image = self.DeclareAbstractInputPort(
            "color_image", AbstractValue.Make(ImageRgba8U())
        )
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)

    def _publish(self, context):
        image = self._image.Eval(context)
        if image.width() == 0 or image.height() == 0:
            return
        data = encode_image_array(
            image.data,
            round(context.get_time() * 1e6),
            order="rgba",
            compression=self._compression,
            quality=self._quality,
        )
        self._lcm.Publish(self._channel, data)
