"""Synthetic top-view frames of a cable on a table, with known truth, for tests and benchmarks.

A frame is rendered through a known pinhole camera (`Camera`, hence a known table homography):
a light grey table (optionally under a lighting gradient), a dark cable drawn along a shape
family's dense curve (`dlo_drake.shapes.family_curve`), a red disc for the marked tool centred
on the cable's first point c_1, and optionally distractors (a dark blob and a smaller red blob,
neither touching the cable), a table-coloured patch that cuts a gap into the cable, blur and
Gaussian noise. Shapes are drawn 4x supersampled and area-averaged, so edges are anti-aliased
with exact coverage and sub-pixel positions.

Truth (`Frame`): the centreline in px; where it leaves the marker disc (`start_px`, the VFP's
point 1); the visible centreline from there (`visible_px`); and `truth_points`, the points at
a given chord spacing along it (`dlo_drake.shapes.sample_at_chord`).
"""

import dataclasses
import math

import cv2
import numpy as np
from scipy.spatial import cKDTree

from dlo_drake.perception.calibration import PlaneCalibration
from dlo_drake.shapes import family_curve, sample_at_chord

_SUPERSAMPLE = 4


@dataclasses.dataclass
class Camera:
    """A pinhole camera above the table, looking at the world origin."""

    image_size: tuple[int, int] = (640, 480)  # (width, height), px.
    focal_px: float = 700.0  # fx = fy, px.
    height_m: float = 1.0  # Distance from the table origin along the optical axis, m.
    tilt_deg: float = 0.0  # Rotation about the world x axis (0: straight down).

    def intrinsics(self) -> np.ndarray:
        """K, 3x3, principal point at the image centre."""
        width, height = self.image_size
        return np.array(
            [
                [self.focal_px, 0.0, (width - 1) / 2],
                [0.0, self.focal_px, (height - 1) / 2],
                [0.0, 0.0, 1.0],
            ]
        )

    def pose(self) -> np.ndarray:
        """X_WC, 4x4 world-from-camera; camera z forward, x right, y down."""
        tilt = math.radians(self.tilt_deg)
        c, s = math.cos(tilt), math.sin(tilt)
        R_tilt = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
        X_WC = np.eye(4)
        X_WC[:3, :3] = R_tilt @ np.diag([1.0, -1.0, -1.0])
        X_WC[:3, 3] = R_tilt @ np.array([0.0, 0.0, self.height_m])
        return X_WC

    def calibration(self) -> PlaneCalibration:
        """The table (z = 0) homography of this camera."""
        return PlaneCalibration.from_pinhole(
            self.intrinsics(), self.pose(), 0.0, image_size=self.image_size
        )


@dataclasses.dataclass
class Scene:
    """What to render. Colours are BGR 0..255; lengths in px unless stated."""

    family: str = "U"  # A dlo_drake.shapes family.
    curve_m: np.ndarray | None = None  # Or an explicit dense (M, 2) centreline in m.
    length_m: float = 0.7  # L, m.
    rotation_deg: float = 0.0  # Rotation of the shape about its bounding-box centre.
    camera: Camera = dataclasses.field(default_factory=Camera)
    cable_width_px: float = 7.0
    cable_bgr: tuple[float, float, float] = (45.0, 40.0, 40.0)
    table_gray: float = 210.0
    marker_radius_px: float = 12.0
    marker_bgr: tuple[float, float, float] = (40.0, 30.0, 215.0)
    gradient: float = 0.0  # Lighting falls by this fraction from the top-left corner.
    # A soft shadow across the whole frame: a vertical band, columns 55-75 % of the width
    # (blurred edges), where the light falls by this fraction (0: none).
    shadow: float = 0.0
    table_edge_px: float = 0.0  # A dark band (the table's edge, grey 50) along the bottom.
    noise_sigma: float = 0.0  # Gaussian noise per channel, grey levels.
    blur_sigma_px: float = 0.0  # Gaussian blur sigma (0: none).
    distractors: bool = False  # A dark blob and a small red blob, off the cable.
    gap_px: float = 0.0  # Length of cable hidden by a table-coloured patch (0: none).
    gap_at: float = 0.5  # Where the gap is, as a fraction of the visible centreline.
    spur_px: float = 0.0  # Length of a stub branching off the cable at `spur_at` (0: none).
    spur_at: float = 0.3  # Where the stub starts, as a fraction of the visible centreline.
    marker_offset_px: tuple[float, float] = (0.0, 0.0)  # Marker moved off c_1 by (du, dv).
    draw_cable: bool = True
    draw_marker: bool = True
    seed: int = 0


@dataclasses.dataclass
class Frame:
    """A rendered frame and its truth (px unless stated)."""

    image: np.ndarray  # (H, W, 3) uint8 BGR.
    calibration: PlaneCalibration  # The true homography.
    curve_m: np.ndarray  # (M, 2) the cable's centreline on the table, m, from c_1.
    curve_px: np.ndarray  # (M, 2) the same in px.
    marker_center_px: np.ndarray  # (2,) the marker disc's centre = c_1 in px.
    start_px: np.ndarray  # (2,) where the centreline leaves the marker disc.
    visible_px: np.ndarray  # (K, 2) the centreline from start_px to the cable's end.
    distractor_centers_px: list  # Centres of the distractor blobs.

    @property
    def visible_length_px(self) -> float:
        """Arc length of the visible centreline."""
        return float(np.linalg.norm(np.diff(self.visible_px, axis=0), axis=1).sum())

    def truth_points(self, num_points: int, spacing_px: float) -> np.ndarray:
        """The (N, 2) points at chord `spacing_px` along the visible centreline from start_px."""
        return sample_at_chord(self.visible_px, spacing_px, num_points)

    def nominal_spacing(self, num_points: int, fraction: float = 0.92) -> float:
        """A spacing at which N points fit, `fraction` of visible length / (N - 1)."""
        return fraction * self.visible_length_px / (num_points - 1)


def _placed_curve(scene: Scene) -> np.ndarray:
    """The family curve rotated about, and centred at, its bounding-box centre (m)."""
    if scene.curve_m is None:
        curve = family_curve(scene.family, scene.length_m)
    else:
        curve = np.asarray(scene.curve_m, float)
    centre = 0.5 * (curve.min(axis=0) + curve.max(axis=0))
    angle = math.radians(scene.rotation_deg)
    rotation = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    return (curve - centre) @ rotation.T


def _resample(polyline: np.ndarray, step: float) -> np.ndarray:
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(polyline, axis=0), axis=1))])
    s = np.append(np.arange(0.0, arc[-1], step), arc[-1])
    return np.column_stack([np.interp(s, arc, polyline[:, 0]), np.interp(s, arc, polyline[:, 1])])


def _hi(points: np.ndarray) -> np.ndarray:
    """Pixel coordinates -> supersampled canvas coordinates, fixed point with 4 fraction bits."""
    return np.round((_SUPERSAMPLE * np.asarray(points) + (_SUPERSAMPLE - 1) / 2) * 16).astype(
        np.int32
    )


class _Coverage:
    """Binary shapes drawn on a supersampled canvas, returned as area coverage 0..1."""

    def __init__(self, image_size):
        self.size = image_size
        width, height = image_size
        self.canvas = np.zeros((height * _SUPERSAMPLE, width * _SUPERSAMPLE), np.uint8)

    def coverage(self) -> np.ndarray:
        small = cv2.resize(self.canvas, self.size, interpolation=cv2.INTER_AREA)
        return small.astype(np.float32)[:, :, None] / 255.0

    def polyline(self, points, width_px):
        thickness = max(1, int(round(_SUPERSAMPLE * width_px)))
        cv2.polylines(self.canvas, [_hi(points)], False, 255, thickness, cv2.LINE_8, shift=4)

    def disc(self, centre, radius_px):
        radius = int(round(_SUPERSAMPLE * radius_px * 16))
        cv2.circle(self.canvas, tuple(_hi(centre)), radius, 255, -1, cv2.LINE_8, shift=4)

    def ellipse(self, centre, axes_px, angle_deg):
        axes = tuple(int(round(_SUPERSAMPLE * a * 16)) for a in axes_px)
        cv2.ellipse(
            self.canvas, tuple(_hi(centre)), axes, angle_deg, 0, 360, 255, -1, cv2.LINE_8, shift=4
        )

    def polygon(self, corners):
        cv2.fillConvexPoly(self.canvas, _hi(corners), 255, cv2.LINE_8, shift=4)


def _exit_point(curve_px: np.ndarray, centre: np.ndarray, radius: float):
    """(index, point): the first crossing of `curve_px` out of the disc, index of the next
    curve point after it."""
    outside = np.flatnonzero(np.linalg.norm(curve_px - centre, axis=1) >= radius)
    end = int(outside[0])
    a, b = curve_px[end - 1], curve_px[end]
    d, f = b - a, a - centre
    qa, qb, qc = d @ d, 2 * (f @ d), f @ f - radius**2
    t = (-qb + math.sqrt(qb * qb - 4 * qa * qc)) / (2 * qa)
    return end, a + t * d


def _free_spots(curve_px, image_size, margin, keep_away, exclude, count):
    """Up to `count` grid spots at least `keep_away` px from the curve and `exclude` points."""
    width, height = image_size
    us, vs = np.meshgrid(
        np.arange(margin, width - margin, 8), np.arange(margin, height - margin, 8)
    )
    spots = np.column_stack([us.ravel(), vs.ravel()]).astype(float)
    distance, _ = cKDTree(curve_px).query(spots)
    chosen = []
    for _ in range(count):
        ok = distance >= keep_away
        for point in exclude + chosen:
            ok &= np.linalg.norm(spots - point, axis=1) >= 2 * keep_away
        if not ok.any():
            break
        # The spot nearest the cable's middle among those far enough away.
        middle = curve_px[len(curve_px) // 2]
        candidates = np.flatnonzero(ok)
        best = candidates[np.argmin(np.linalg.norm(spots[candidates] - middle, axis=1))]
        chosen.append(spots[best])
    return chosen


def hairpin(leg_m: float = 0.3, bend_radius_m: float = 0.03, return_m: float = 0.25):
    """A dense hairpin: a straight leg along +x, a half circle, a shorter leg back (m)."""
    leg = np.column_stack([np.linspace(0.0, leg_m, 600), np.zeros(600)])
    angle = np.linspace(-math.pi / 2, math.pi / 2, 200)[1:]
    bend = np.column_stack(
        [leg_m + bend_radius_m * np.cos(angle), bend_radius_m + bend_radius_m * np.sin(angle)]
    )
    back = np.column_stack(
        [np.linspace(leg_m, leg_m - return_m, 500)[1:], np.full(499, 2 * bend_radius_m)]
    )
    return np.vstack([leg, bend, back])


def render(scene: Scene) -> Frame:
    """Render `scene` into a frame with its truth."""
    camera = scene.camera
    width, height = camera.image_size
    calibration = camera.calibration()
    curve_m = _placed_curve(scene)
    curve_px = calibration.to_pixels(curve_m)
    margin = scene.marker_radius_px + scene.cable_width_px
    if curve_px.min() < margin or np.any(curve_px.max(axis=0) > np.array([width, height]) - margin):
        raise ValueError(f"the {scene.family} cable does not fit in the {width}x{height} image")
    centre = curve_px[0]
    end, start = _exit_point(curve_px, centre, scene.marker_radius_px)
    visible = np.vstack([start, curve_px[end:]])
    rng = np.random.default_rng(scene.seed)

    u = np.arange(width, dtype=np.float32)[None, :] / width
    v = np.arange(height, dtype=np.float32)[:, None] / height
    light = 1.0 - scene.gradient * (0.7 * u + 0.3 * v)
    if scene.shadow > 0:
        band = ((u >= 0.55) & (u <= 0.75)).astype(np.float32) * np.ones_like(v)
        light = light * (1.0 - scene.shadow * cv2.GaussianBlur(band, (0, 0), 6.0))
    light = light[:, :, None]
    table = np.full((height, width, 3), scene.table_gray, np.float32) * light
    image = table.copy()

    def paint(coverage: _Coverage, bgr):
        nonlocal image
        alpha = coverage.coverage()
        colour = np.asarray(bgr, np.float32) * light if bgr is not None else table
        image = image * (1.0 - alpha) + colour * alpha

    def along(fraction):
        """The visible centreline's point at `fraction` of its length, its tangent, normal."""
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(visible, axis=0), axis=1))])
        k = int(np.searchsorted(arc, fraction * arc[-1]))
        tangent = visible[k + 1] - visible[k - 1]
        tangent /= np.linalg.norm(tangent)
        return visible[k], tangent, np.array([-tangent[1], tangent[0]])

    if scene.draw_cable:
        cable = _Coverage(camera.image_size)
        cable.polyline(_resample(curve_px, 0.5), scene.cable_width_px)
        if scene.spur_px > 0:
            point, _, normal = along(scene.spur_at)
            cable.polyline(np.array([point, point + scene.spur_px * normal]), scene.cable_width_px)
        paint(cable, scene.cable_bgr)
    if scene.gap_px > 0:
        point, tangent, normal = along(scene.gap_at)
        half_t, half_n = scene.gap_px / 2, 2.0 * scene.cable_width_px
        corners = [
            point + sign_t * half_t * tangent + sign_n * half_n * normal
            for sign_t, sign_n in ((-1, -1), (1, -1), (1, 1), (-1, 1))
        ]
        patch = _Coverage(camera.image_size)
        patch.polygon(np.array(corners))
        paint(patch, None)
    if scene.draw_marker:
        marker = _Coverage(camera.image_size)
        marker.disc(centre + np.asarray(scene.marker_offset_px), scene.marker_radius_px)
        paint(marker, scene.marker_bgr)
    spots = []
    if scene.distractors:
        spots = _free_spots(curve_px, camera.image_size, 40, 35.0, [centre], 2)
        if len(spots) < 2:
            raise ValueError("no room for the distractors")
        blob = _Coverage(camera.image_size)
        blob.ellipse(spots[0], (16.0, 9.0), 30.0)
        paint(blob, (70.0, 70.0, 75.0))
        red = _Coverage(camera.image_size)
        red.disc(spots[1], 0.6 * scene.marker_radius_px)
        paint(red, scene.marker_bgr)
    if scene.table_edge_px > 0:
        edge = _Coverage(camera.image_size)
        top = height - scene.table_edge_px
        edge.polygon(np.array([[-1.0, top], [width + 1.0, top], [width + 1.0, height + 1.0],
                               [-1.0, height + 1.0]]))  # fmt: skip
        paint(edge, (50.0, 50.0, 50.0))
    if scene.blur_sigma_px > 0:
        image = cv2.GaussianBlur(image, (0, 0), scene.blur_sigma_px)
    if scene.noise_sigma > 0:
        image = image + rng.normal(0.0, scene.noise_sigma, image.shape).astype(np.float32)
    image = np.clip(np.round(image), 0, 255).astype(np.uint8)
    return Frame(
        image=image,
        calibration=calibration,
        curve_m=curve_m,
        curve_px=curve_px,
        marker_center_px=centre,
        start_px=start,
        visible_px=visible,
        distractor_centers_px=spots,
    )


def render_checkerboard(
    camera: Camera,
    pattern_size: tuple[int, int] = (7, 5),
    square_m: float = 0.03,
    origin_m=(-0.09, -0.06),
    table_gray: float = 150.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A chessboard lying on the table: (BGR image, inner corners in m, their true pixels).

    Inner corner (i, j), i along x, is at origin_m + square_m (i, j); a white border of one
    square surrounds the board's (columns + 1) x (rows + 1) squares.
    """
    columns, rows = pattern_size
    width, height = camera.image_size
    calibration = camera.calibration()
    origin = np.asarray(origin_m, float)
    canvas = _Coverage(camera.image_size)

    def quad(x0, y0, x1, y1):
        corners = origin + np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]) * square_m
        return calibration.to_pixels(corners)

    white = _Coverage(camera.image_size)
    white.polygon(quad(-2, -2, columns + 1, rows + 1))
    for i in range(-1, columns):
        for j in range(-1, rows):
            if (i + j) % 2 == 0:
                canvas.polygon(quad(i, j, i + 1, j + 1))
    image = np.full((height, width, 1), table_gray, np.float32)
    image = image * (1 - white.coverage()) + 255.0 * white.coverage()
    image = image * (1 - canvas.coverage()) + 20.0 * canvas.coverage()
    image = np.repeat(np.clip(np.round(image), 0, 255).astype(np.uint8), 3, axis=2)
    i, j = np.meshgrid(np.arange(columns), np.arange(rows))
    corners_m = origin + square_m * np.column_stack([i.ravel(), j.ravel()])
    return image, corners_m, calibration.to_pixels(corners_m)
