"""Tests of dlo_drake.perception.lcm_images: lcmt_image_array encode/decode, against Drake's own
ImageToLcmImageArrayT and LcmImageArrayToImages, and the publisher system."""

import zlib

import cv2
import numpy as np
import pytest
from drake import lcmt_image, lcmt_image_array
from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.lcm import _Serializer_
from pydrake.systems.primitives import ConstantValueSource
from pydrake.systems.sensors import (
    ImageRgba8U,
    ImageToLcmImageArrayT,
    LcmImageArrayToImages,
    PixelType,
)

from dlo_drake.perception.lcm_images import (
    ImageArrayPublisher,
    LcmImageError,
    decode_color_image,
    encode_image_array,
)
from dlo_drake.testing import Scene, render

# The JPEG round trip of the synthetic frame (noise sigma 2) at quality 90: mean |error| per
# channel was 1.66 grey levels when this was written.
JPEG_MEAN_ERROR = 2.0


@pytest.fixture(scope="module")
def frame_bgr():
    return render(Scene(family="U", noise_sigma=2.0)).image


def rgba_of(bgr: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGBA)


@pytest.mark.parametrize(
    "order, conversion",
    [
        ("bgr", None),
        ("rgb", cv2.COLOR_BGR2RGB),
        ("bgra", cv2.COLOR_BGR2BGRA),
        ("rgba", cv2.COLOR_BGR2RGBA),
    ],
)
@pytest.mark.parametrize("compression", ["raw", "zlib", "png"])
def test_lossless_round_trip(frame_bgr, order, conversion, compression):
    """Raw, zlib and PNG messages decode to exactly the pixels sent, in every channel order."""
    pixels = frame_bgr if conversion is None else cv2.cvtColor(frame_bgr, conversion)
    data = encode_image_array(pixels, 1234567, order=order, compression=compression)
    rgba, utime = decode_color_image(data)
    assert utime == 1234567
    np.testing.assert_array_equal(rgba, rgba_of(frame_bgr))


def test_jpeg_round_trip(frame_bgr):
    """A quality-90 JPEG decodes to the frame within JPEG_MEAN_ERROR grey levels on average,
    in a tenth of the raw size."""
    data = encode_image_array(frame_bgr, 0, compression="jpeg", quality=90)
    rgba, _ = decode_color_image(data)
    error = np.abs(rgba[:, :, :3].astype(int) - rgba_of(frame_bgr)[:, :, :3])
    assert error.mean() < JPEG_MEAN_ERROR
    assert np.all(rgba[:, :, 3] == 255)
    assert len(data) < frame_bgr.nbytes / 10


def test_padded_rows_and_grey():
    """A raw image whose rows are padded (row_stride > width * channels), and a grey one,
    decode to the right pixels."""
    rng = np.random.default_rng(1)
    grey = rng.integers(0, 256, (7, 5), dtype=np.uint8)
    padded = np.zeros((7, 8), np.uint8)
    padded[:, :5] = grey
    image = lcmt_image()
    image.width, image.height, image.row_stride = 5, 7, 8
    image.pixel_format = lcmt_image.PIXEL_FORMAT_GRAY
    image.channel_type = lcmt_image.CHANNEL_TYPE_UINT8
    image.compression_method = lcmt_image.COMPRESSION_METHOD_NOT_COMPRESSED
    image.data = padded.tobytes()
    image.size = len(image.data)
    message = lcmt_image_array()
    message.num_images = 1
    message.images = [image]
    rgba, _ = decode_color_image(message.encode())
    np.testing.assert_array_equal(rgba[:, :, 0], grey)
    np.testing.assert_array_equal(rgba[:, :, 2], grey)


@pytest.mark.parametrize("do_compress", [False, True])
def test_decodes_drakes_image_to_lcm_image_array(frame_bgr, do_compress):
    """A message from Drake's ImageToLcmImageArrayT (raw or zlib RGBA) decodes exactly."""
    encoder = ImageToLcmImageArrayT(do_compress=do_compress)
    port = encoder.DeclareImageInputPort[PixelType.kRgba8U]("color")
    context = encoder.CreateDefaultContext()
    image = ImageRgba8U(frame_bgr.shape[1], frame_bgr.shape[0])
    image.mutable_data[:] = rgba_of(frame_bgr)
    port.FixValue(context, image)
    message = encoder.get_output_port(0).EvalAbstract(context)
    rgba, _ = decode_color_image(_Serializer_[lcmt_image_array]().Serialize(message))
    np.testing.assert_array_equal(rgba, rgba_of(frame_bgr))


@pytest.mark.parametrize(
    "order, compression",
    [("rgb", "raw"), ("rgba", "raw"), ("rgba", "zlib"), ("bgr", "png"), ("bgr", "jpeg")],
)
def test_drakes_lcm_image_array_to_images_reads_ours(frame_bgr, order, compression):
    """Drake's LcmImageArrayToImages decodes our messages to the same image as ours does (the
    JPEG one too: both decode the same file)."""
    conversions = {"rgb": cv2.COLOR_BGR2RGB, "rgba": cv2.COLOR_BGR2RGBA}
    pixels = cv2.cvtColor(frame_bgr, conversions[order]) if order in conversions else frame_bgr
    data = encode_image_array(pixels, 0, order=order, compression=compression)
    serializer = _Serializer_[lcmt_image_array]()
    value = serializer.CreateDefaultValue()
    serializer.Deserialize(data, value)
    decoder = LcmImageArrayToImages()
    context = decoder.CreateDefaultContext()
    decoder.get_input_port(0).FixValue(context, value)
    drakes = decoder.GetOutputPort("color_image").Eval(context).data
    ours, _ = decode_color_image(data)
    # libjpeg builds may round the chroma upsampling differently by one level.
    np.testing.assert_allclose(drakes, ours, atol=1 if compression == "jpeg" else 0)


def _message(**fields) -> bytes:
    """A 4x2 raw RGB message with `fields` changed."""
    image = lcmt_image()
    image.width, image.height, image.row_stride = 4, 2, 12
    image.pixel_format = lcmt_image.PIXEL_FORMAT_RGB
    image.channel_type = lcmt_image.CHANNEL_TYPE_UINT8
    image.compression_method = lcmt_image.COMPRESSION_METHOD_NOT_COMPRESSED
    image.data = bytes(24)
    for key, value in fields.items():
        setattr(image, key, value)
    image.size = fields.get("size", len(image.data))
    message = lcmt_image_array()
    message.num_images = 1
    message.images = [image]
    return message.encode()


@pytest.mark.parametrize(
    "data, reason",
    [
        (b"\x00garbage", "not an lcmt_image_array"),
        (_message(pixel_format=lcmt_image.PIXEL_FORMAT_DEPTH), "no colour or grey image"),
        (_message(width=0), "image size 0x2"),
        (_message(channel_type=lcmt_image.CHANNEL_TYPE_UINT16), "expected UINT8"),
        (_message(data=bytes(20)), "20 bytes of pixels, 4x2 needs 24"),
        (_message(row_stride=8), "row_stride 8 < 12"),
        (_message(compression_method=lcmt_image.COMPRESSION_METHOD_ZLIB), "does not inflate"),
        (_message(compression_method=lcmt_image.COMPRESSION_METHOD_JPEG), "JPEG payload does"),
        (_message(compression_method=7), "compression_method 7"),
        (
            _message(
                compression_method=lcmt_image.COMPRESSION_METHOD_PNG,
                data=cv2.imencode(".png", np.zeros((3, 3, 3), np.uint8))[1].tobytes(),
            ),
            "PNG payload is 3x3, the header says 4x2",
        ),
    ],
    ids=lambda value: value if isinstance(value, str) else "",
)
def test_bad_messages_raise_lcm_image_error(data, reason):
    """Each malformed message raises LcmImageError saying what is wrong, in one line."""
    with pytest.raises(LcmImageError, match=reason) as raised:
        decode_color_image(data)
    assert "\n" not in str(raised.value)


def test_zlib_payload_is_deflate_of_the_rows(frame_bgr):
    """A zlib message's payload inflates to the raw rows (what Drake's decoder expects)."""
    message = lcmt_image_array.decode(encode_image_array(frame_bgr, 0, compression="zlib"))
    assert zlib.decompress(message.images[0].data) == frame_bgr.tobytes()


@pytest.mark.parametrize(
    "kwargs, reason",
    [
        ({"order": "grb"}, "order must be one of"),
        ({"compression": "gif"}, "compression must be one of"),
        ({"quality": 0}, "quality must be"),
        ({"order": "rgba"}, r"image must be \(H, W, 4\)"),
    ],
)
def test_encode_rejects_bad_arguments(frame_bgr, kwargs, reason):
    """Bad encoder arguments raise a ValueError naming the argument."""
    with pytest.raises(ValueError, match=reason):
        encode_image_array(frame_bgr, 0, **kwargs)


def _published(image: ImageRgba8U, duration: float) -> list[bytes]:
    """The messages an ImageArrayPublisher (PNG, period 0.1 s) of a constant `image` sends."""
    lcm = DrakeLcm("memq://")
    received = []
    lcm.Subscribe("CAMERA", received.append)
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantValueSource(AbstractValue.Make(image)))
    publisher = builder.AddSystem(ImageArrayPublisher(lcm, "CAMERA", 0.1, "png"))
    builder.Connect(source.get_output_port(), publisher.get_input_port())
    Simulator(builder.Build()).AdvanceTo(duration)
    lcm.HandleSubscriptions(0)
    return received


def test_publisher_sends_each_period_stamped_with_the_time(frame_bgr):
    """ImageArrayPublisher sends one message per period, stamped with the diagram time (µs)."""
    image = ImageRgba8U(frame_bgr.shape[1], frame_bgr.shape[0])
    image.mutable_data[:] = rgba_of(frame_bgr)
    decoded = [decode_color_image(data) for data in _published(image, 0.25)]
    assert [utime for _, utime in decoded] == [0, 100000, 200000]
    for rgba, _ in decoded:
        np.testing.assert_array_equal(rgba, rgba_of(frame_bgr))


def test_publisher_skips_empty_images():
    """An empty (0 x 0) image, "no frame", is not sent."""
    assert _published(ImageRgba8U(), 0.25) == []
