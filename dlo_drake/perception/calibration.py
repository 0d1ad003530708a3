"""Table-plane calibration: pixels <-> metres on the table (docs/method.md, Perception).

The DLO lies on the table, the plane z = `plane_height` of the world frame, so a top-view camera
maps table points to pixels by a plane homography `H` (3x3, metres -> pixels):

    s [u, v, 1]^T = H [x, y, 1]^T

with (x, y) in m in the world (table) frame and (u, v) in pixels, u the column (right) and v the
row (down), pixel centres at integer coordinates (OpenCV's convention). Lens distortion is not
modelled: undistort the frames first (cv2.undistort) if the lens needs it.

`PlaneCalibration` holds H and converts both ways. Constructors:

- `from_pinhole(K, X_WC, plane_height)`: from camera intrinsics and pose (e.g. a Drake
  `RgbdSensor`'s `CameraInfo` and the camera body's pose);
- `from_point_pairs(points_m, points_px)`: from >= 4 measured table points and their pixels;
- `from_checkerboard(image, pattern_size, square_size_m, origin_m)`: from a chessboard lying on
  the table (cv2.findChessboardCorners + cv2.cornerSubPix). A ChArUco board (cv2.aruco in
  opencv-contrib) would fix the board's orientation without the convention below; not
  implemented.

Files (`save` / `load`) are plain YAML with these fields:

    homography_m_to_px: [[h00, h01, h02], [h10, h11, h12], [h20, h21, h22]]  # required, H
    image_size: [width, height]      # optional, pixels (null when unknown)
    rms_reprojection_px: 0.12        # optional, the fit's RMS reprojection error in pixels

Every user mistake raises `CalibrationError` (a ValueError) whose message names what is wrong,
and for files, the file and the field.
"""

import dataclasses
import math
from pathlib import Path

import cv2
import numpy as np
import yaml

from dlo_drake.errors import UserError

HOMOGRAPHY_FIELD = "homography_m_to_px"
IMAGE_SIZE_FIELD = "image_size"
RMS_FIELD = "rms_reprojection_px"

# Singular values of H below this fraction of the largest make it degenerate (a plane seen
# edge-on, or collinear point pairs).
_MIN_CONDITION = 1e-9


class CalibrationError(UserError):
    """A calibration that cannot be built, read or used; the message names what is wrong."""


def _as_points(points, name: str, minimum: int = 1) -> tuple[np.ndarray, bool]:
    """`points` as a finite float `(M, 2)` array and whether a single `(2,)` point was given."""
    try:
        array = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise CalibrationError(f"{name} must be a list of [x, y] pairs, got {points!r}") from None
    single = array.shape == (2,)
    if single:
        array = array[None, :]
    if array.ndim != 2 or array.shape[1] != 2:
        raise CalibrationError(
            f"{name} must be an (M, 2) array of [x, y] pairs, got shape {array.shape}"
        )
    if array.shape[0] < minimum:
        raise CalibrationError(f"{name} needs at least {minimum} points, got {array.shape[0]}")
    if not np.all(np.isfinite(array)):
        raise CalibrationError(f"{name} has non-finite values")
    return array, single


def _apply(H: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The homography `H` applied to `(M, 2)` points (inhomogeneous in and out)."""
    mapped = points @ H[:, :2].T + H[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        return mapped[:, :2] / mapped[:, 2:3]


def _jacobian(H: np.ndarray, point: np.ndarray) -> np.ndarray:
    """The 2x2 Jacobian of the map `H` at the inhomogeneous `point`."""
    x = np.array([point[0], point[1], 1.0])
    w = H[2] @ x
    image = (H[:2] @ x) / w
    return (H[:2, :2] - np.outer(image, H[2, :2])) / w


@dataclasses.dataclass(frozen=True)
class PlaneCalibration:
    """A table-plane homography, metres -> pixels.

    Args:
        homography: H, 3x3, mapping [x, y, 1] (m, table frame) to s [u, v, 1] (pixels). It is
            stored scaled so that H[2, 2] = 1 (or to unit Frobenius norm when H[2, 2] is 0: the
            table origin on the horizon).
        image_size: (width, height) of the frames in pixels, or None when unknown.
        rms_reprojection_px: RMS reprojection error in pixels of the fit that made H, or None.

    Raises:
        CalibrationError: H is not a finite, invertible 3x3 matrix, or image_size is bad.
    """

    homography: np.ndarray
    image_size: tuple[int, int] | None = None
    rms_reprojection_px: float | None = None

    def __post_init__(self):
        try:
            H = np.array(self.homography, dtype=float)
        except (TypeError, ValueError):
            raise CalibrationError(
                f"homography must be a 3x3 matrix of numbers, got {self.homography!r}"
            ) from None
        if H.shape != (3, 3) or not np.all(np.isfinite(H)):
            raise CalibrationError(f"homography must be a finite 3x3 matrix, got {H.tolist()}")
        singular = np.linalg.svd(H, compute_uv=False)
        if singular[0] == 0 or singular[-1] < _MIN_CONDITION * singular[0]:
            raise CalibrationError(
                f"homography is singular (singular values {singular.tolist()}): the plane is "
                "seen edge-on or the calibration data are degenerate"
            )
        H = H / H[2, 2] if abs(H[2, 2]) > 1e-12 * singular[0] else H / np.linalg.norm(H)
        H.setflags(write=False)
        object.__setattr__(self, "homography", H)
        inverse = np.linalg.inv(H)
        inverse.setflags(write=False)
        object.__setattr__(self, "_inverse", inverse)
        if self.image_size is not None:
            size = tuple(self.image_size)
            if len(size) != 2 or not all(
                isinstance(n, (int, np.integer)) and not isinstance(n, bool) and n > 0 for n in size
            ):
                raise CalibrationError(
                    f"image_size must be [width, height] positive integers, got {size!r}"
                )
            object.__setattr__(self, "image_size", (int(size[0]), int(size[1])))
        if self.rms_reprojection_px is not None:
            rms = float(self.rms_reprojection_px)
            if not (math.isfinite(rms) and rms >= 0):
                raise CalibrationError(f"rms_reprojection_px must be >= 0, got {rms!r}")
            object.__setattr__(self, "rms_reprojection_px", rms)

    # Conversions.

    def to_pixels(self, points_m) -> np.ndarray:
        """Table points in m, `(M, 2)` or `(2,)`, to pixels (u, v), same shape."""
        points, single = _as_points(points_m, "points_m")
        pixels = _apply(self.homography, points)
        return pixels[0] if single else pixels

    def to_metres(self, points_px) -> np.ndarray:
        """Pixels (u, v), `(M, 2)` or `(2,)`, to table points in m, same shape.

        A pixel above the table's horizon (only possible for a strongly tilted camera) has no
        table point; it maps to a point behind the camera, or inf.
        """
        points, single = _as_points(points_px, "points_px")
        metres = _apply(self._inverse, points)
        return metres[0] if single else metres

    def metres_per_pixel_at(self, point_px) -> float:
        """The table length in m that one pixel spans at pixel `point_px` (u, v).

        The geometric mean over directions, `sqrt(|det J|)` with J the 2x2 Jacobian of
        pixels -> metres there; for a camera looking straight down it is `height / f` in every
        direction.
        """
        point, _ = _as_points(point_px, "point_px")
        return math.sqrt(abs(np.linalg.det(_jacobian(self._inverse, point[0]))))

    def spacing_px(self, segment_length_m: float, near_point_m) -> float:
        """The pixel length of a `segment_length_m` m table segment near `near_point_m` (x, y).

        Use it for the VFP's mask radius: `spacing_px(l_s, near_point_m=<the DLO's middle>)`.
        For a tilted camera the scale varies over the image; the value is exact (to first
        order) at `near_point_m` and averaged over directions.
        """
        length = float(segment_length_m)
        if not (math.isfinite(length) and length > 0):
            raise CalibrationError(f"segment_length_m must be a finite number > 0, got {length}")
        point, _ = _as_points(near_point_m, "near_point_m")
        scale = math.sqrt(abs(np.linalg.det(_jacobian(self.homography, point[0]))))
        return length * scale

    def reprojection_errors_px(self, points_m, points_px) -> np.ndarray:
        """Pixel distances between `to_pixels(points_m)` and the measured `points_px`."""
        return np.linalg.norm(self.to_pixels(points_m) - np.asarray(points_px, float), axis=-1)

    # Constructors.

    @classmethod
    def from_pinhole(
        cls,
        K,
        X_WC,
        plane_height: float = 0.0,
        image_size: tuple[int, int] | None = None,
    ) -> "PlaneCalibration":
        """The homography of an ideal pinhole camera looking at the plane z = plane_height.

        Args:
            K: 3x3 intrinsics [[fx, s, cx], [0, fy, cy], [0, 0, 1]] in pixels.
            X_WC: 4x4 pose of the camera frame C in the world frame W (world-from-camera), with
                C's z forward along the optical axis, x right, y down (the OpenCV convention,
                and Drake's for `RgbdSensor` camera frames).
            plane_height: z of the table plane in W, m.
            image_size: (width, height) in pixels to record, optional.

        Raises:
            CalibrationError: bad K or X_WC, or the plane seen edge-on / behind the camera.
        """
        K = np.asarray(K, dtype=float)
        if K.shape != (3, 3) or not np.all(np.isfinite(K)):
            raise CalibrationError(f"K must be a finite 3x3 matrix, got {K.tolist()}")
        if K[0, 0] <= 0 or K[1, 1] <= 0 or np.any(K[[1, 2, 2], [0, 0, 1]] != 0) or K[2, 2] != 1:
            raise CalibrationError(
                f"K must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0, got {K.tolist()}"
            )
        X_WC = np.asarray(X_WC, dtype=float)
        if X_WC.shape != (4, 4) or not np.all(np.isfinite(X_WC)):
            raise CalibrationError(f"X_WC must be a finite 4x4 matrix, got shape {X_WC.shape}")
        R_WC = X_WC[:3, :3]
        if (
            not np.allclose(R_WC.T @ R_WC, np.eye(3), atol=1e-6)
            or np.linalg.det(R_WC) < 0
            or not np.allclose(X_WC[3], [0, 0, 0, 1])
        ):
            raise CalibrationError("X_WC must be a rigid transform (a rotation and a translation)")
        height = float(plane_height)
        if not math.isfinite(height):
            raise CalibrationError(f"plane_height must be finite, got {plane_height!r}")
        p_WC = X_WC[:3, 3]
        R_CW = R_WC.T
        # A table point p_W = (x, y, h) in camera coordinates: x r1 + y r2 + (h r3 + t).
        t = -R_CW @ p_WC
        columns = np.column_stack([R_CW[:, 0], R_CW[:, 1], height * R_CW[:, 2] + t])
        # The camera must be above or below the plane, not in it, and see its front side.
        depth_of_view = p_WC[2] - height
        if abs(depth_of_view) < 1e-9:
            raise CalibrationError("the camera lies in the table plane")
        if depth_of_view * R_WC[2, 2] >= 0:
            raise CalibrationError(
                "the camera looks away from the table plane (its z axis must point towards it)"
            )
        return cls(K @ columns, image_size=image_size)

    @classmethod
    def from_point_pairs(
        cls,
        points_m,
        points_px,
        image_size: tuple[int, int] | None = None,
        ransac_threshold_px: float | None = None,
    ) -> "PlaneCalibration":
        """The homography fitted to >= 4 table points (m) and their pixels (cv2.findHomography).

        Args:
            points_m: `(M, 2)` table points in m, M >= 4, not all on one line.
            points_px: `(M, 2)` the same points' pixels (u, v).
            image_size: (width, height) to record, optional.
            ransac_threshold_px: None for a least-squares fit of all pairs; a pixel threshold
                for RANSAC when some pairs may be wrong.

        Raises:
            CalibrationError: too few or mismatched pairs, or degenerate ones (collinear).
        """
        metres, _ = _as_points(points_m, "points_m", minimum=4)
        pixels, _ = _as_points(points_px, "points_px", minimum=4)
        if metres.shape != pixels.shape:
            raise CalibrationError(
                f"points_m and points_px must pair up, got {len(metres)} and {len(pixels)} points"
            )
        for name, points in (("points_m", metres), ("points_px", pixels)):
            spread = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
            if spread[0] == 0 or spread[1] < 1e-6 * spread[0]:
                raise CalibrationError(f"{name} are degenerate: all on one line (or one point)")
        if ransac_threshold_px is None:
            H, _ = cv2.findHomography(metres, pixels, 0)
        else:
            H, _ = cv2.findHomography(metres, pixels, cv2.RANSAC, float(ransac_threshold_px))
        if H is None:
            raise CalibrationError("the point pairs are degenerate: no homography fits them")
        calibration = cls(H, image_size=image_size)
        errors = calibration.reprojection_errors_px(metres, pixels)
        return dataclasses.replace(
            calibration, rms_reprojection_px=float(np.sqrt(np.mean(errors**2)))
        )

    @classmethod
    def from_checkerboard(
        cls,
        image,
        pattern_size: tuple[int, int],
        square_size_m: float,
        origin_m=(0.0, 0.0),
    ) -> "PlaneCalibration":
        """The homography from a chessboard lying flat on the table.

        Board frame: x runs along the board's rows of `pattern_size[0]` inner corners, y along
        its columns of `pattern_size[1]`, z up towards the camera (right-handed as seen from
        above); the inner corner (i, j) is at `origin_m + square_size_m * (i, j)`. OpenCV may
        report the corners from either end of the board; of the two corners that fit this frame
        the origin is the one nearer the image's bottom-left (smaller u - v). So put the board's
        axes along the table's x and y and the origin corner towards the image's bottom-left,
        or for an unambiguous frame use `from_point_pairs` (or a ChArUco board).

        Args:
            image: BGR or grey 8-bit image of the board.
            pattern_size: (columns, rows) of INNER corners, e.g. (7, 5) for an 8 x 6 board;
                prefer columns != rows.
            square_size_m: side of a square, m.
            origin_m: table coordinates (x, y) in m of the origin corner.

        Raises:
            CalibrationError: bad arguments or no board found.
        """
        array = np.asarray(image)
        if array.dtype != np.uint8 or array.ndim not in (2, 3):
            raise CalibrationError(
                f"image must be an 8-bit grey or BGR image, got {array.dtype} {array.shape}"
            )
        gray = array if array.ndim == 2 else cv2.cvtColor(array, cv2.COLOR_BGR2GRAY)
        try:
            columns, rows = (int(n) for n in pattern_size)
        except (TypeError, ValueError):
            raise CalibrationError(
                f"pattern_size must be (columns, rows), got {pattern_size!r}"
            ) from None
        if columns < 2 or rows < 2:
            raise CalibrationError(f"pattern_size needs >= 2 corners each way, got {pattern_size}")
        square = float(square_size_m)
        if not (math.isfinite(square) and square > 0):
            raise CalibrationError(f"square_size_m must be > 0, got {square_size_m!r}")
        origin, _ = _as_points(origin_m, "origin_m")
        flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
        found, corners = cv2.findChessboardCorners(gray, (columns, rows), flags=flags)
        if not found:
            raise CalibrationError(
                f"no chessboard of {columns} x {rows} inner corners found in the image"
            )
        criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-3)
        corners = cv2.cornerSubPix(gray, corners, (5, 5), (-1, -1), criteria)
        grid = corners.reshape(rows, columns, 2).astype(float)
        # Right-handed as seen from above: +x (along a row) and +y (to the next row) appear
        # clockwise in the image, whose v axis points down.
        along_x = grid[0, -1] - grid[0, 0]
        along_y = grid[-1, 0] - grid[0, 0]
        if along_x[0] * along_y[1] - along_x[1] * along_y[0] > 0:
            grid = grid[::-1]
        rotated = grid[::-1, ::-1]
        if (rotated[0, 0, 0] - rotated[0, 0, 1]) < (grid[0, 0, 0] - grid[0, 0, 1]):
            grid = rotated
        i, j = np.meshgrid(np.arange(columns), np.arange(rows))
        metres = origin[0] + square * np.column_stack([i.ravel(), j.ravel()])
        return cls.from_point_pairs(metres, grid.reshape(-1, 2), image_size=gray.shape[::-1])

    # Files.

    def save(self, path) -> None:
        """Write the calibration as YAML (fields in the module docstring)."""
        path = Path(path)
        data = {
            HOMOGRAPHY_FIELD: [[float(v) for v in row] for row in self.homography],
            IMAGE_SIZE_FIELD: None if self.image_size is None else list(self.image_size),
            RMS_FIELD: self.rms_reprojection_px,
        }
        header = (
            "# dlo_drake table-plane calibration (dlo_drake.perception.calibration).\n"
            f"# {HOMOGRAPHY_FIELD}: 3x3 H, s [u, v, 1] = H [x, y, 1], (x, y) table m, (u, v) px.\n"
            f"# {IMAGE_SIZE_FIELD}: [width, height] px or null; {RMS_FIELD}: px or null.\n"
        )
        try:
            path.write_text(header + yaml.safe_dump(data, sort_keys=False))
        except OSError as error:
            raise CalibrationError(f"{path}: cannot write the calibration: {error}") from None

    @classmethod
    def load(cls, path) -> "PlaneCalibration":
        """Read a calibration written by `save` (or by hand, fields in the module docstring).

        Raises:
            CalibrationError: the file is missing or unreadable, is not YAML, or a field is
                missing or bad; the message names the file and the field.
        """
        path = Path(path)
        try:
            text = path.read_text()
        except FileNotFoundError:
            raise CalibrationError(f"{path}: no such calibration file") from None
        except (OSError, UnicodeDecodeError) as error:
            raise CalibrationError(f"{path}: cannot read the calibration: {error}") from None
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as error:
            raise CalibrationError(f"{path}: not valid YAML: {error}") from None
        if not isinstance(data, dict):
            raise CalibrationError(
                f"{path}: expected a mapping with field {HOMOGRAPHY_FIELD!r}, got "
                f"{type(data).__name__}"
            )
        unknown = sorted(set(data) - {HOMOGRAPHY_FIELD, IMAGE_SIZE_FIELD, RMS_FIELD})
        if unknown:
            raise CalibrationError(
                f"{path}: unknown field(s) {', '.join(map(repr, unknown))}; valid fields are "
                f"{HOMOGRAPHY_FIELD}, {IMAGE_SIZE_FIELD}, {RMS_FIELD}"
            )
        if HOMOGRAPHY_FIELD not in data:
            raise CalibrationError(f"{path}: missing field {HOMOGRAPHY_FIELD!r} (a 3x3 list)")
        H = data[HOMOGRAPHY_FIELD]
        if not (
            isinstance(H, list)
            and len(H) == 3
            and all(isinstance(row, list) and len(row) == 3 for row in H)
            and all(_is_number(v) for row in H for v in row)
        ):
            raise CalibrationError(
                f"{path}: field {HOMOGRAPHY_FIELD!r} must be a 3x3 list of numbers, got {H!r}"
            )
        size = data.get(IMAGE_SIZE_FIELD)
        if size is not None and not (
            isinstance(size, list)
            and len(size) == 2
            and all(isinstance(n, int) and not isinstance(n, bool) and n > 0 for n in size)
        ):
            raise CalibrationError(
                f"{path}: field {IMAGE_SIZE_FIELD!r} must be [width, height] positive integers "
                f"or null, got {size!r}"
            )
        rms = data.get(RMS_FIELD)
        if rms is not None and not (_is_number(rms) and rms >= 0):
            raise CalibrationError(
                f"{path}: field {RMS_FIELD!r} must be a number >= 0 or null, got {rms!r}"
            )
        try:
            return cls(H, image_size=None if size is None else tuple(size), rms_reprojection_px=rms)
        except CalibrationError as error:
            raise CalibrationError(f"{path}: field {HOMOGRAPHY_FIELD!r}: {error}") from None


def _is_number(value) -> bool:
    """Whether `value` is a finite int or float (not a bool)."""
    return (
        isinstance(value, (int, float))
        and not isinstance(value, bool)
        and math.isfinite(float(value))
    )
