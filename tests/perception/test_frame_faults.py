"""Tests of dlo_drake.perception.frame_faults: the faults' geometry and statistics, their
determinism, the field checks and the LeafSystem."""

import itertools
import math

import cv2
import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.sensors import ImageRgba8U

from dlo_drake.perception.frame_faults import (
    DISTRACTOR_RGB,
    FrameFaultInjector,
    FrameFaults,
    add_noise,
    apply_frame_faults,
    frame_faults_problem,
    frame_outcome,
    motion_blur,
    occlude,
    second_marker_centre,
)
from dlo_drake.testing import Camera

TABLE = 200


def table_frame(width=320, height=240) -> np.ndarray:
    rgba = np.full((height, width, 4), TABLE, np.uint8)
    rgba[..., 3] = 255
    return rgba


def test_defaults_pass_frames_unchanged_and_load_from_yaml():
    """No fault leaves the frame as it is; the fields load with Drake's yaml."""
    rgba = table_frame()
    rgba[100:110, 50:250, :3] = 20
    np.testing.assert_array_equal(apply_frame_faults(rgba, FrameFaults(), 3.0, 1.0), rgba)
    faults = yaml_load_typed(
        schema=FrameFaults, data="{noise_sigma: 5, gaps: [[2.0, 1.0]], second_marker: 1.0}"
    )
    assert faults.noise_sigma == 5 and faults.gaps == [[2.0, 1.0]] and faults.second_marker == 1
    assert frame_faults_problem(faults, "shape_source.faults") is None


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("drop_fraction", 1.5, "a number in [0, 1]"),
        ("occlusion", -0.1, "a number in [0, 1]"),
        ("black_fraction", math.nan, "a number in [0, 1]"),
        ("noise_sigma", -5.0, "a finite number >= 0"),
        ("blur_px", math.inf, "a finite number >= 0"),
        ("second_marker", -1.0, "a finite number >= 0"),
        ("start_s", -1.0, "a finite number >= 0"),
        ("blur_deg", math.nan, "a finite number (deg)"),
        ("seed", -1, "an integer >= 0"),
        ("gaps", [[1.0]], "[start_s >= 0, duration_s > 0]"),
        ("gaps", [[1.0, 0.0]], "[start_s >= 0, duration_s > 0]"),
    ],
)
def test_bad_fields_give_one_line_naming_the_field(field, value, expected):
    """Each bad value gives '<prefix>.<field>: expected ..., got ...' on one line."""
    problem = frame_faults_problem(FrameFaults(**{field: value}), "shape_source.faults")
    name = f"{field}[0]" if field == "gaps" else field
    assert problem.startswith(f"shape_source.faults.{name}: expected {expected}, got ")
    assert "\n" not in problem


def test_draws_depend_only_on_seed_and_frame_time():
    """The same frame time gives the same frame however often it is made; other frames and
    other seeds give other noise."""
    rgba = table_frame()
    faults = FrameFaults(noise_sigma=10.0, seed=4)
    first = apply_frame_faults(rgba, faults, 2.0, 0.5)
    np.testing.assert_array_equal(first, apply_frame_faults(rgba, faults, 2.0, 0.5))
    np.testing.assert_array_equal(first, apply_frame_faults(rgba, faults, 2.0 + 1e-9, 0.5))
    assert np.any(first != apply_frame_faults(rgba, faults, 2.5, 0.5))
    other_seed = FrameFaults(noise_sigma=10.0, seed=5)
    assert np.any(first != apply_frame_faults(rgba, other_seed, 2.0, 0.5))


def test_drop_and_black_fractions_and_gaps():
    """10 % drops and 5 % black frames over 4000 frames come within 1.5 points of their
    fractions; a gap [2, 1] s hides exactly the frames at 2, 2.25, 2.5, 2.75 s; before
    start_s nothing but gaps acts."""
    faults = FrameFaults(drop_fraction=0.1, black_fraction=0.05, seed=1)
    outcomes = [frame_outcome(faults, float(k), 1.0) for k in range(4000)]
    assert abs(outcomes.count("dropped") / 4000 - 0.1) < 0.015
    assert abs(outcomes.count("black") / 4000 - 0.05 * 0.9) < 0.015
    gap = FrameFaults(gaps=[[2.0, 1.0]], drop_fraction=1.0, start_s=10.0)
    times = [0.25 * k for k in range(20)]
    missing = [t for t in times if frame_outcome(gap, t, 0.25) == "missing"]
    assert missing == [2.0, 2.25, 2.5, 2.75]
    assert all(frame_outcome(gap, t, 0.25) == "frame" for t in times if t not in missing)
    assert frame_outcome(gap, 10.0, 0.25) == "dropped"
    rgba = table_frame()
    assert apply_frame_faults(rgba, gap, 2.5, 0.25).shape == (0, 0, 4)
    black = apply_frame_faults(rgba, FrameFaults(black_fraction=1.0), 0.0, 1.0)
    assert black.shape == rgba.shape and black[..., :3].max() == 0 and black[..., 3].min() == 255


def test_noise_has_the_requested_sigma():
    """Noise of sigma 10 on a mid-grey frame has mean 0 and standard deviation 10 +- 0.2."""
    image = np.full((200, 200, 3), 128, np.uint8)
    noisy = add_noise(image, 10.0, np.random.default_rng(0)).astype(float) - 128
    assert abs(noisy.mean()) < 0.1 and abs(noisy.std() - 10.0) < 0.2


@pytest.mark.parametrize(("length", "angle"), [(6.0, 0.0), (10.0, 90.0), (8.0, 30.0)])
def test_motion_blur_smears_a_point_into_a_streak(length, angle):
    """A bright pixel becomes a streak of its brightness (sum kept) along `angle` whose
    variance along it is length^2 / 12 (a uniform motion) and across it under 0.2 px^2."""
    image = np.zeros((61, 61, 1), np.uint8)
    image[30, 30] = 255
    streak = motion_blur(np.repeat(image, 3, axis=2).astype(np.float32), length, angle)[..., 0]
    assert streak.sum() == pytest.approx(255.0, rel=1e-4)
    vs, us = np.mgrid[:61, :61] - 30.0
    weights = streak / streak.sum()
    direction = np.array([math.cos(math.radians(angle)), math.sin(math.radians(angle))])
    along = us * direction[0] + vs * direction[1]
    across = -us * direction[1] + vs * direction[0]
    assert (weights * along**2).sum() == pytest.approx(length**2 / 12, rel=0.1)
    assert (weights * across**2).sum() < 0.2


def test_occlusion_hides_the_requested_length():
    """On a straight 200 px cable a 20 % occlusion hides 40 +- 1.5 px of its middle in the
    table's colour, and the rest stays."""
    image = np.full((100, 300, 3), TABLE, np.uint8)
    cv2.line(image, (50, 50), (250, 50), (20, 20, 20), 3)
    cable = np.array([[50.0, 50.0], [250.0, 50.0]])
    hidden = occlude(image, cable, 0.2, 11.0)
    dark = hidden[50, 50:251, 0] < 110
    assert abs(np.count_nonzero(~dark) - 40) <= 1.5
    assert dark[:75].all() and dark[-75:].all()
    assert np.all(hidden[40:61, 130:170] >= TABLE - 1)


def test_second_marker_is_placed_off_the_cable():
    """The distractor's centre is 4 radii + 10 px from the cable and inside the image; the
    same seed gives the same spot, and no room gives None."""
    cable = np.array([[40.0, 120.0], [160.0, 60.0], [280.0, 120.0]])
    centre = second_marker_centre(cable, (320, 240), 6.0, seed=2)
    dense = np.vstack([np.linspace(a, b, 200) for a, b in itertools.pairwise(cable)])
    assert np.min(np.linalg.norm(dense - centre, axis=1)) >= 34.0 - 1e-9
    assert 14 <= centre[0] <= 306 and 14 <= centre[1] <= 226
    np.testing.assert_array_equal(centre, second_marker_centre(cable, (320, 240), 6.0, seed=2))
    assert second_marker_centre(cable, (320, 240), 60.0, seed=2) is None


def test_injector_system_matches_the_pure_function():
    """The system's output is apply_frame_faults of its input at the context's time, with the
    cable and marker scaled through the calibration; a gap gives a 0 x 0 image."""
    camera = Camera()
    calibration = camera.calibration()
    points = np.column_stack([np.linspace(-0.2, 0.2, 10), np.zeros(10)])
    faults = FrameFaults(occlusion=0.3, second_marker=1.0, noise_sigma=5.0, gaps=[[3.0, 1.0]])
    injector = FrameFaultInjector(faults, calibration, 10, 1.0, 0.012, 0.007)
    context = injector.CreateDefaultContext()
    frame = ImageRgba8U(640, 480)
    frame.mutable_data[:] = table_frame(640, 480)
    injector.GetInputPort("color_image").FixValue(context, frame)
    injector.GetInputPort("dlo_points").FixValue(context, points.reshape(-1))
    context.SetTime(2.0)
    out = injector.GetOutputPort("color_image").Eval(context).data
    px_per_m = 700.0  # focal / height of the synthetic camera
    expected = apply_frame_faults(
        frame.data,
        faults,
        2.0,
        1.0,
        calibration.to_pixels(points),
        0.012 * px_per_m,
        0.007 * px_per_m,
    )
    np.testing.assert_array_equal(out, expected)
    red = np.all(np.abs(out[..., :3].astype(int) - DISTRACTOR_RGB) < 30, axis=2)
    assert abs(np.count_nonzero(red) - math.pi * (0.012 * px_per_m) ** 2) < 30
    context.SetTime(3.0)
    assert injector.GetOutputPort("color_image").Eval(context).data.shape == (0, 0, 4)


def test_injector_refuses_bad_faults():
    """A bad field is a ValueError naming it."""
    with pytest.raises(ValueError, match=r"faults.drop_fraction: expected a number in \[0, 1\]"):
        FrameFaultInjector(
            FrameFaults(drop_fraction=2.0), Camera().calibration(), 10, 1.0, 0.01, 0.01
        )
