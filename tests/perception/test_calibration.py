"""Tests of dlo_drake.perception.calibration: table-plane homographies, pixels <-> metres."""

import math

import cv2
import numpy as np
import pytest

from dlo_drake.perception.calibration import CalibrationError, PlaneCalibration
from dlo_drake.testing import Camera, render_checkerboard

TILTED = Camera(image_size=(640, 480), focal_px=700.0, height_m=1.0, tilt_deg=12.0)


def yawed_pose(yaw_deg: float, tilt_deg: float, position) -> np.ndarray:
    """X_WC of a camera looking down, yawed about world z then tilted about its own x."""
    yaw, tilt = math.radians(yaw_deg), math.radians(tilt_deg)
    R_yaw = np.array(
        [[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]]
    )
    R_tilt = np.array(
        [[1, 0, 0], [0, math.cos(tilt), -math.sin(tilt)], [0, math.sin(tilt), math.cos(tilt)]]
    )
    X_WC = np.eye(4)
    X_WC[:3, :3] = R_yaw @ np.diag([1.0, -1.0, -1.0]) @ R_tilt
    X_WC[:3, 3] = position
    return X_WC


def table_grid(half_width=0.3, count=7) -> np.ndarray:
    """A grid of table points in m."""
    x, y = np.meshgrid(np.linspace(-half_width, half_width, count), np.linspace(-0.2, 0.2, count))
    return np.column_stack([x.ravel(), y.ravel()])


def test_pinhole_matches_opencv_projection():
    """from_pinhole maps table points exactly as cv2.projectPoints projects them (1e-6 px)."""
    K = np.array([[650.0, 0.0, 330.0], [0.0, 640.0, 245.0], [0.0, 0.0, 1.0]])  # No skew: see
    # cv2.projectPoints, which ignores K[0, 1].
    X_WC = yawed_pose(25.0, 15.0, [0.1, -0.3, 1.1])
    plane_height = 0.05
    calibration = PlaneCalibration.from_pinhole(K, X_WC, plane_height)
    points_m = table_grid()
    R_CW = X_WC[:3, :3].T
    rvec, _ = cv2.Rodrigues(R_CW)
    tvec = -R_CW @ X_WC[:3, 3]
    points_3d = np.column_stack([points_m, np.full(len(points_m), plane_height)])
    expected, _ = cv2.projectPoints(points_3d, rvec, tvec, K, None)
    np.testing.assert_allclose(calibration.to_pixels(points_m), expected.reshape(-1, 2), atol=1e-6)


def test_round_trip_and_single_points():
    """to_metres inverts to_pixels (1e-12 m), for arrays and single (2,) points alike."""
    calibration = TILTED.calibration()
    points_m = table_grid()
    np.testing.assert_allclose(
        calibration.to_metres(calibration.to_pixels(points_m)), points_m, atol=1e-12
    )
    single = calibration.to_pixels([0.1, 0.2])
    assert single.shape == (2,)
    np.testing.assert_allclose(calibration.to_metres(single), [0.1, 0.2], atol=1e-12)


def test_scale_of_a_camera_looking_straight_down():
    """Looking straight down from h with focal f, a pixel spans h / f m and l_s spans l_s f / h."""
    camera = Camera(focal_px=800.0, height_m=1.25)
    calibration = camera.calibration()
    for pixel in ([0.0, 0.0], [320.0, 240.0], [600.0, 20.0]):
        assert calibration.metres_per_pixel_at(pixel) == pytest.approx(1.25 / 800.0, rel=1e-9)
    assert calibration.spacing_px(0.05, [0.1, -0.1]) == pytest.approx(0.05 * 800 / 1.25, rel=1e-9)


def test_spacing_varies_with_tilt():
    """With a tilted camera the table nearer the camera spans more pixels per metre."""
    calibration = TILTED.calibration()
    near, far = calibration.spacing_px(0.05, [0.0, -0.2]), calibration.spacing_px(0.05, [0.0, 0.2])
    assert near != pytest.approx(far, rel=0.01)
    # First-order check: a short segment's pixel length.
    segment = calibration.to_pixels([[0.0, -0.2], [0.001, -0.2]])
    assert np.linalg.norm(np.diff(segment, axis=0)) * 50 == pytest.approx(near, rel=0.05)


def test_pinhole_rejects_bad_cameras():
    """A camera looking away from the table, in it, or with a bad K or pose is rejected."""
    K = Camera().intrinsics()
    up = np.eye(4)
    up[2, 3] = 1.0  # z forward = world z up: looks away from the table below.
    with pytest.raises(CalibrationError, match="looks away"):
        PlaneCalibration.from_pinhole(K, up, 0.0)
    down = Camera().pose()
    with pytest.raises(CalibrationError, match="lies in the table plane"):
        PlaneCalibration.from_pinhole(K, down, 1.0)
    with pytest.raises(CalibrationError, match="K must be"):
        PlaneCalibration.from_pinhole(np.diag([700.0, 700.0, 2.0]), down, 0.0)
    skewed = down.copy()
    skewed[:3, :3] *= 2.0
    with pytest.raises(CalibrationError, match="rigid transform"):
        PlaneCalibration.from_pinhole(K, skewed, 0.0)


def test_point_pairs_recover_a_known_homography():
    """Four exact pairs recover H (1e-4 px); 20 pairs with 0.3 px noise, to 0.25 px mean."""
    truth = TILTED.calibration()
    corners = np.array([[-0.3, -0.2], [0.3, -0.2], [0.3, 0.2], [-0.3, 0.2]])
    exact = PlaneCalibration.from_point_pairs(corners, truth.to_pixels(corners))
    np.testing.assert_allclose(exact.homography, truth.homography, rtol=1e-6, atol=1e-9)
    grid = table_grid()
    np.testing.assert_allclose(exact.to_pixels(grid), truth.to_pixels(grid), atol=1e-4)
    assert exact.rms_reprojection_px < 1e-4

    rng = np.random.default_rng(3)
    points_m = rng.uniform([-0.3, -0.2], [0.3, 0.2], (20, 2))
    noisy = truth.to_pixels(points_m) + rng.normal(0.0, 0.3, (20, 2))
    fitted = PlaneCalibration.from_point_pairs(points_m, noisy)
    errors = np.linalg.norm(fitted.to_pixels(grid) - truth.to_pixels(grid), axis=1)
    assert errors.mean() < 0.25
    assert errors.max() < 1.0  # At the grid's corners, where the fit extrapolates.
    assert 0.1 < fitted.rms_reprojection_px < 0.5


def test_point_pairs_ransac_ignores_an_outlier():
    """With ransac_threshold_px a grossly wrong pair does not bend the fit (0.01 px)."""
    truth = TILTED.calibration()
    points_m = table_grid(count=4)
    pixels = truth.to_pixels(points_m)
    pixels[5] += [40.0, -25.0]
    fitted = PlaneCalibration.from_point_pairs(points_m, pixels, ransac_threshold_px=2.0)
    grid = table_grid()
    assert np.abs(fitted.to_pixels(grid) - truth.to_pixels(grid)).max() < 0.01


def test_point_pairs_reject_degenerate_input():
    """Fewer than 4 pairs, mismatched counts and collinear points raise CalibrationError."""
    pixels = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 80.0], [0.0, 80.0]])
    metres = pixels / 1000.0
    with pytest.raises(CalibrationError, match="at least 4"):
        PlaneCalibration.from_point_pairs(metres[:3], pixels[:3])
    with pytest.raises(CalibrationError, match="pair up"):
        PlaneCalibration.from_point_pairs(np.vstack([metres, [[0.5, 0.5]]]), pixels)
    line = np.column_stack([np.linspace(0, 0.3, 5), np.linspace(0, 0.1, 5)])
    with pytest.raises(CalibrationError, match="one line"):
        PlaneCalibration.from_point_pairs(line, line * 1000.0)
    with pytest.raises(CalibrationError, match="singular"):
        PlaneCalibration(np.zeros((3, 3)))


def test_checkerboard_on_a_rendered_board():
    """A rendered chessboard gives corners within 0.5 px and table points within 1 mm."""
    pattern, square, origin = (7, 5), 0.03, (-0.09, -0.06)
    image, corners_m, corners_px = render_checkerboard(TILTED, pattern, square, origin)
    calibration = PlaneCalibration.from_checkerboard(image, pattern, square, origin)
    assert calibration.image_size == TILTED.image_size
    assert np.linalg.norm(calibration.to_pixels(corners_m) - corners_px, axis=1).max() < 0.5
    assert np.linalg.norm(calibration.to_metres(corners_px) - corners_m, axis=1).max() < 1e-3
    # Over the board's whole area too, not only at the corners.
    x, y = np.meshgrid(np.linspace(-1, 7, 9) * square, np.linspace(-1, 5, 7) * square)
    grid = origin + np.column_stack([x.ravel(), y.ravel()])
    truth = TILTED.calibration()
    assert np.linalg.norm(calibration.to_metres(truth.to_pixels(grid)) - grid, axis=1).max() < 1e-3
    assert calibration.rms_reprojection_px < 0.3


def test_checkerboard_errors():
    """No board in the image, or bad arguments, raise CalibrationError."""
    blank = np.full((480, 640, 3), 180, np.uint8)
    with pytest.raises(CalibrationError, match="no chessboard"):
        PlaneCalibration.from_checkerboard(blank, (7, 5), 0.03)
    with pytest.raises(CalibrationError, match="square_size_m"):
        PlaneCalibration.from_checkerboard(blank, (7, 5), 0.0)
    with pytest.raises(CalibrationError, match="8-bit"):
        PlaneCalibration.from_checkerboard(blank.astype(float), (7, 5), 0.03)


def test_yaml_round_trip(tmp_path):
    """save then load gives back H, the image size and the RMS error."""
    calibration = PlaneCalibration.from_point_pairs(
        table_grid(count=3), TILTED.calibration().to_pixels(table_grid(count=3)), (640, 480)
    )
    path = tmp_path / "calibration.yaml"
    calibration.save(path)
    loaded = PlaneCalibration.load(path)
    np.testing.assert_allclose(loaded.homography, calibration.homography, rtol=1e-15, atol=0)
    assert loaded.image_size == (640, 480)
    assert loaded.rms_reprojection_px == calibration.rms_reprojection_px
    assert "homography_m_to_px" in path.read_text()


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("image_size: [640, 480]\n", "missing field 'homography_m_to_px'"),
        ("homography_m_to_px: [[1, 0, 0], [0, 1, 0]]\n", "field 'homography_m_to_px' must be"),
        ("homography_m_to_px: [[1, 0, 0], [0, 1, 0], [0, 0, x]]\n", "'homography_m_to_px'"),
        ("homography_m_to_px: [[0, 0, 0], [0, 0, 0], [0, 0, 0]]\n",
         "'homography_m_to_px'.*singular"),
        ("homography_m_to_px: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\nimage_size: [640]\n",
         "field 'image_size'"),
        ("homography_m_to_px: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\nrms_reprojection_px: -1\n",
         "field 'rms_reprojection_px'"),
        ("homography_m_to_px: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\nhomograhpy: 1\n",
         "unknown field.*'homograhpy'"),
        ("- 1\n- 2\n", "expected a mapping"),
        ("homography_m_to_px: [[1, 0\n", "not valid YAML"),
    ],
)  # fmt: skip
def test_bad_yaml_names_the_file_and_field(tmp_path, text, match):
    """A bad calibration file raises CalibrationError naming the file and the bad field."""
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(CalibrationError, match=match) as caught:
        PlaneCalibration.load(path)
    assert str(path) in str(caught.value)


def test_missing_yaml_file(tmp_path):
    """A missing calibration file is named in the error."""
    with pytest.raises(CalibrationError, match="no such calibration file"):
        PlaneCalibration.load(tmp_path / "nowhere.yaml")
