import numpy as np
import pytest
from pydrake.systems.sensors import ImageRgba8U

from dlo_drake.perception.camera import TopCamera
from dlo_drake.perception.pixel_area import PixelAreaImage


def test_each_output_pixel_is_the_mean_of_its_block():
    """Golden values: a 6x6 frame of known values averaged in 3x3 blocks into 2x2 pixels."""
    rendered = ImageRgba8U(6, 6)
    values = np.arange(36, dtype=np.uint8).reshape(6, 6) * 7
    rendered.mutable_data[:] = values[:, :, None]
    system = PixelAreaImage(2, 2, 3)
    context = system.CreateDefaultContext()
    system.get_input_port().FixValue(context, rendered)
    image = system.get_output_port().Eval(context)
    assert (image.width(), image.height()) == (2, 2)
    expected = values.reshape(2, 3, 2, 3).astype(float).mean(axis=(1, 3))
    np.testing.assert_allclose(image.data[:, :, 0], expected, atol=0.5)
    np.testing.assert_array_equal(image.data[:, :, 0], image.data[:, :, 3])


def test_a_frame_of_the_wrong_size_is_refused():
    system = PixelAreaImage(4, 3, 2)
    context = system.CreateDefaultContext()
    system.get_input_port().FixValue(context, ImageRgba8U(8, 8))
    with pytest.raises(ValueError, match="8x6 px"):
        system.get_output_port().Eval(context)
    with pytest.raises(ValueError, match=">= 2"):
        PixelAreaImage(4, 3, 1)


def test_rendered_intrinsics_are_the_frame_intrinsics_at_s_times_the_resolution():
    """A block of s x s rendered pixels is one frame pixel: the rendered principal point
    (s W - 1) / 2 is the centre of the frame's (W - 1) / 2 block, s f the focal length."""
    camera = TopCamera(center=[0.0, 0.0], height=1.0, yaw_deg=0.0, pixel_samples=3)
    frame, rendered = camera.info(), camera.rendered_info()
    assert (rendered.width(), rendered.height()) == (1920, 1440)
    assert rendered.focal_x() == pytest.approx(3 * frame.focal_x())
    for centre, rendered_centre in (
        (frame.center_x(), rendered.center_x()),
        (frame.center_y(), rendered.center_y()),
    ):
        assert rendered_centre == pytest.approx(3 * centre + 1)  # block (c) spans 3c .. 3c + 2
    with pytest.raises(ValueError, match="pixel_samples"):
        TopCamera(center=[0.0, 0.0], height=1.0, yaw_deg=0.0, pixel_samples=0)
