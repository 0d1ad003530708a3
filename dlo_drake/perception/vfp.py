"""Virtual feature points (VFP): N points along a DLO in a top-view image (REFERENCE.md section 9).

The algorithm of Almaghout & Klimchik (2022b), as summarised in the paper's section 7.1:

1. Marker: colour segmentation (HSV) finds the colour-marked tool of gripper 1, which clamps the
   DLO's first point c_1. The largest marker-coloured blob wins, unless a second one is
   comparable (`marker_ambiguity_ratio` of its area): then the marker is ambiguous.
2. DLO: the cable is segmented (default: darker than the local table brightness, so uneven
   lighting does not matter; fixed, Otsu and adaptive thresholds and an edge filter are
   options), then cleaned by morphology (opening removes noise, closing bridges small gaps).
   Marker-coloured pixels never count as cable.
3. Centreline: Guo-Hall thinning (1992; `cv2.ximgproc.thinning`) gives a one-pixel skeleton.
4. Path: the skeleton pixels become a graph (8-neighbours, plus "bridges" between skeleton
   ends of different pieces that face each other across a gap of up to `gap_bridge_px`). The
   walk starts at the skeleton pixel nearest the marker; the centreline is the longest
   shortest path from there (Dijkstra), which leaves spurs and distractors out and orders the
   pixels. It is resampled at 1 px, smoothed, and each sample is moved across the cable to the
   midpoint of its two edges in the grey image: sub-pixel accuracy (a one-pixel skeleton alone
   is off-centre by half a pixel on an even-width cable).
5. Start point (point 1): the tool covers the cable near its clamp, so c_1 itself is not
   visible. Point 1 is where the visible centreline, continued along its tangent, meets the
   marker's boundary: the point where the cable leaves the tool. The clamp point c_1 lies
   inside the tool, a fixed tool-geometry offset back along the cable from point 1 (the
   consumer knows the tool; `VfpResult.marker_centroid_px` is also reported).
6. Sliding circular mask: a circle of radius `spacing_px` centred at the current point meets
   the centreline; the next point is the first crossing reached by walking FORWARD along the
   ordered path (where the cable bends back within one radius the circle meets it several
   times: the crossings behind the current point or further along are never taken). The
   crossing is interpolated on the polyline (sub-pixel). The mask slides there; repeat to N
   points. This is the same chord rule as `dlo_drake.shapes.sample_at_chord`, so a rendered
   shape is sampled back into the same points.

Units: pixels (px) throughout. Image points are (u, v) = (column, row), pixel centres at integer
coordinates (OpenCV's convention). Times in s.

Not handled (known limits): a cable that crosses itself (the longest path then cuts across the
crossing); a dark second tool or arm at the far end (its blob joins the cable mask, so point N
may land on it: mask it out first); lens distortion (undistort the frame first); a constant
mask radius in px, so with a strongly tilted camera chords in metres vary over the image.

Every frame that cannot be sampled raises a `VfpError` subclass with a one-line reason: an empty
(0 x 0) image, the contract for "no frame arrived" (`NoFrameError`); a frame that is not 8-bit
BGR(A) (`FrameFormatError`); a uniform one, such as an all-black frame (`BlankFrameError`); no
marker (`NoMarkerError`) or two comparable ones (`AmbiguousMarkerError`); no cable at the
marker (`NoDloError`); too short a centreline (`TooFewPointsError`). Each carries a BGR
diagnostic image in `error.debug_image` (None when there is no image to draw on); OpenCV
exceptions never escape. Bad arguments (N, spacing, config) raise ValueError.

Faulted frames (measured on rendered 640x480 frames, `tests/reliability/perception_fault_cases.py`):
Gaussian noise up to sigma 20 grey levels and motion blur up to about the cable's width leave
the points within a few mm; a hidden stretch of cable longer than `gap_bridge_px` shortens the
centreline, which `TooFewPointsError` (with `spacing_px` given) or the consumer's length check
reports. Known limit: motion blur over about 1.5 cable widths may shift the points along the
cable by up to 20 mm without an error (a thin cable smeared to half its contrast).

No Drake here: pure numpy, scipy and OpenCV (`opencv-contrib-python-headless`, for
`cv2.ximgproc`).
"""

import dataclasses
import json
import math
import time
from pathlib import Path

import cv2
import numpy as np
from scipy.optimize import brentq
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra
from scipy.spatial import cKDTree

from dlo_drake.shapes import circle_crossing

THRESHOLD_METHODS = ("background", "fixed", "otsu", "adaptive")
THINNING_TYPES = {
    "guo_hall": cv2.ximgproc.THINNING_GUOHALL,
    "zhang_suen": cv2.ximgproc.THINNING_ZHANGSUEN,
}

# Ring of the 8 neighbours (dv, du) in circular order, for the skeleton-end test.
_RING = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))
# Half of the 8-neighbourhood (the other half is the same edges seen from the other end).
_HALF_NEIGHBOURS = ((0, 1), (1, -1), (1, 0), (1, 1))


def _default_marker_ranges() -> list[list[int]]:
    # Red wraps around hue 0: OpenCV's 8-bit hue is 0..179 (degrees / 2), so red is two ranges.
    return [[0, 100, 80, 10, 255, 255], [170, 100, 80, 180, 255, 255]]


@dataclasses.dataclass
class VfpConfig:
    """Settings of the VFP detector (pixels unless stated). Defaults suit a dark cable, 5-15 px
    wide, on a light table, with a red marked tool, in 640x480 to 1280x720 frames."""

    # Marker (the colour-marked tool of gripper 1).
    # HSV ranges [h_lo, s_lo, v_lo, h_hi, s_hi, v_hi], inclusive, in OpenCV's 8-bit HSV (h in
    # 0..179 = degrees / 2, s and v in 0..255); a pixel in any range is marker-coloured.
    marker_hsv_ranges: list[list[int]] = dataclasses.field(default_factory=_default_marker_ranges)
    marker_open_px: int = 3  # Opening kernel (ellipse diameter) against speckle; <= 1: none.
    min_marker_area_px: int = 40  # Smallest marker blob, px^2; smaller ones are not the tool.
    marker_margin_px: int = 3  # Cable pixels within this of any marker colour are dropped.
    # A second marker-coloured blob of at least this fraction of the largest one's area (and
    # of min_marker_area_px) makes the marker ambiguous (AmbiguousMarkerError); > 1: never.
    marker_ambiguity_ratio: float = 0.5
    # A frame whose colour channels all have a standard deviation below this is uniform
    # (all black, all white, a covered lens): BlankFrameError. Grey levels; 0: no check.
    min_frame_std: float = 2.0

    # DLO segmentation.
    dlo_polarity: str = "dark"  # "dark": cable darker than the table; "light": brighter.
    threshold_method: str = "background"  # One of THRESHOLD_METHODS:
    # "background": cable where it is `dlo_contrast` darker than the local table brightness
    #   (a grey closing over `background_kernel_px`, on a 4x smaller image): robust to lighting.
    # "fixed": grey <= `dlo_threshold`; "otsu": Otsu's global threshold;
    # "adaptive": cv2.adaptiveThreshold (mean of `adaptive_block_px`, minus `adaptive_offset`).
    dlo_contrast: float = 0.3  # "background": relative darkening, (table - grey) / table.
    background_kernel_px: int = 41  # "background": > 2x the cable width, < the table's extent.
    dlo_threshold: int = 100  # "fixed": grey level 0..255.
    adaptive_block_px: int = 51  # "adaptive": odd block size.
    adaptive_offset: float = 15.0  # "adaptive": grey levels below the block mean.
    presmooth_px: int = 5  # Gaussian pre-smoothing kernel size (odd); <= 1: none.
    # Edge support: > 0 keeps only cable pixels within this distance of a Canny edge
    # (thresholds below), which drops soft-edged dark regions such as shadows. 0: off.
    edge_band_px: int = 0
    canny_low: float = 30.0
    canny_high: float = 90.0
    open_px: int = 3  # Opening kernel (ellipse diameter) of the cable mask; <= 1: none.
    close_px: int = 5  # Closing kernel: bridges mask gaps of about this size; <= 1: none.
    min_dlo_area_px: int = 100  # Smaller mask components are noise, px^2.

    # Centreline and path.
    thinning: str = "guo_hall"  # "guo_hall" (the paper's) or "zhang_suen".
    gap_bridge_px: float = 25.0  # Link skeleton ends of different pieces up to this apart.
    gap_bridge_angle_deg: float = 45.0  # ... if both ends point at each other within this.
    max_start_distance_px: float = 25.0  # The centreline must start this close to the marker.
    path_smoothing_px: float = 1.0  # Half-width of the moving average along the path; 0: none.
    refine_centreline: bool = True  # Centre the path on the cable's grey profile (sub-pixel).
    start_fit_skip_px: float = 6.0  # Skip this much of the path's start (thinning artefacts),
    start_fit_length_px: float = 15.0  # fit a curve to the next this much, and continue it to
    # the marker's edge: a line (default), or a parabola (less bias on a cable already bending
    # at the tool, but noisier: use start_fit_length_px >= 35 with it).
    start_fit_quadratic: bool = False
    end_fit_skip_px: float = 4.0  # Replace this much of the path's far end (thinning's hook at
    end_fit_length_px: float = 15.0  # the cable's end) by the line fitted to this much before it.

    def validate(self) -> None:
        """Raise ValueError naming the first bad field."""
        ranges = self.marker_hsv_ranges
        if not ranges or not all(
            len(r) == 6 and all(isinstance(v, (int, np.integer)) for v in r) for r in ranges
        ):
            raise ValueError(
                "VfpConfig.marker_hsv_ranges must be a non-empty list of "
                f"[h_lo, s_lo, v_lo, h_hi, s_hi, v_hi] integers, got {ranges!r}"
            )
        if self.dlo_polarity not in ("dark", "light"):
            raise ValueError(
                f"VfpConfig.dlo_polarity must be 'dark' or 'light', got {self.dlo_polarity!r}"
            )
        if self.threshold_method not in THRESHOLD_METHODS:
            raise ValueError(
                f"VfpConfig.threshold_method must be one of {', '.join(THRESHOLD_METHODS)}, "
                f"got {self.threshold_method!r}"
            )
        if self.thinning not in THINNING_TYPES:
            raise ValueError(
                f"VfpConfig.thinning must be one of {', '.join(THINNING_TYPES)}, "
                f"got {self.thinning!r}"
            )
        for name in (
            "marker_open_px",
            "min_marker_area_px",
            "marker_margin_px",
            "presmooth_px",
            "edge_band_px",
            "open_px",
            "close_px",
            "min_dlo_area_px",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
                raise ValueError(f"VfpConfig.{name} must be an integer >= 0, got {value!r}")
        for name in ("background_kernel_px", "adaptive_block_px"):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or value < 3:
                raise ValueError(f"VfpConfig.{name} must be an integer >= 3, got {value!r}")
        positive = (
            "dlo_contrast",
            "gap_bridge_angle_deg",
            "max_start_distance_px",
            "marker_ambiguity_ratio",
        )
        non_negative = (
            "min_frame_std",
            "adaptive_offset",
            "canny_low",
            "canny_high",
            "gap_bridge_px",
            "path_smoothing_px",
            "start_fit_skip_px",
            "start_fit_length_px",
            "end_fit_skip_px",
            "end_fit_length_px",
        )
        for name in positive + non_negative:
            value = getattr(self, name)
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
            ok = ok and math.isfinite(value) and (value > 0 if name in positive else value >= 0)
            if not ok:
                bound = "> 0" if name in positive else ">= 0"
                raise ValueError(f"VfpConfig.{name} must be a finite number {bound}, got {value!r}")
        if not 0 <= self.dlo_threshold <= 255:
            raise ValueError(f"VfpConfig.dlo_threshold must be in 0..255, got {self.dlo_threshold}")
        if self.dlo_contrast >= 1:
            raise ValueError(f"VfpConfig.dlo_contrast must be < 1, got {self.dlo_contrast}")


@dataclasses.dataclass
class VfpResult:
    """What `detect` found. Image coordinates are (u, v) = (column, row) in px.

    Attributes:
        points_px: `(N, 2)` the virtual feature points; point 1 (`points_px[0]`) is where the
            cable leaves the marked tool (see the module docstring), point N the last one the
            mask reached (at the centreline's far end when no spacing was given).
        spacing_px: the mask radius used, px (the chord between consecutive points).
        marker_centroid_px: `(2,)` centroid of the marker blob.
        path_px: `(M, 2)` the ordered, smoothed centreline from point 1 to its far end, ~1 px
            steps.
        path_length_px: the path's arc length, px.
        skeleton_px: `(K, 2)` integer (u, v) of every thinned pixel (spurs and distractors too).
        gaps_bridged: how many skeleton gaps the path jumps.
        marker_mask: `(H, W)` uint8, 255 on the marker blob.
        dlo_mask: `(H, W)` uint8, 255 on the cable mask components that were thinned.
        timings: seconds per stage: "marker", "segmentation", "thinning", "path", "sampling",
            and "total".
    """

    points_px: np.ndarray
    spacing_px: float
    marker_centroid_px: np.ndarray
    path_px: np.ndarray
    path_length_px: float
    skeleton_px: np.ndarray
    gaps_bridged: int
    marker_mask: np.ndarray
    dlo_mask: np.ndarray
    timings: dict[str, float]


class VfpError(ValueError):
    """The VFP could not sample the DLO in this image.

    Attributes:
        debug_image: BGR image showing what was found (masks, skeleton, points) and the reason;
            None when the frame is empty or not an image.
    """

    def __init__(self, message: str, debug_image: np.ndarray | None):
        super().__init__(message)
        self.debug_image = debug_image


class NoFrameError(VfpError):
    """An empty (0 x 0) image: no frame arrived."""


class FrameFormatError(VfpError):
    """The frame is not an (H, W, 3) BGR or (H, W, 4) BGRA uint8 image of at least 16 px."""


class BlankFrameError(VfpError):
    """A uniform frame (all black, all white, a covered lens): nothing to see."""


class NoMarkerError(VfpError):
    """No marker-coloured blob of at least `min_marker_area_px` in the image."""


class AmbiguousMarkerError(VfpError):
    """Two marker-coloured blobs of comparable size: which one is the tool is unknown.

    Attributes:
        areas_px: the two largest blobs' areas, px^2, largest first.
        centroids_px: `(2, 2)` their centroids (u, v).
    """

    def __init__(self, message: str, debug_image: np.ndarray, areas_px, centroids_px):
        super().__init__(message, debug_image)
        self.areas_px = tuple(areas_px)
        self.centroids_px = np.asarray(centroids_px, float)


class NoDloError(VfpError):
    """No cable-like region, or none starting near the marker."""


class TooFewPointsError(VfpError):
    """The visible centreline holds fewer than the N points asked for.

    Attributes:
        points_px: `(k, 2)` the k < N points that fit.
        num_found: k.
        num_points: N.
    """

    def __init__(self, message: str, debug_image: np.ndarray, points_px: np.ndarray, num_points):
        super().__init__(message, debug_image)
        self.points_px = points_px
        self.num_found = len(points_px)
        self.num_points = num_points


class VfpInputError(ValueError):
    """A user-facing input problem of `vfp_command` (missing or unreadable image...)."""


# Detection.


def detect(
    image_bgr: np.ndarray,
    num_points: int,
    spacing_px: float | None = None,
    config: VfpConfig | None = None,
) -> VfpResult:
    """Sample the DLO in a top-view frame into N virtual feature points.

    Args:
        image_bgr: `(H, W, 3)` uint8 BGR frame (OpenCV's channel order; BGRA is accepted).
        num_points: N >= 2.
        spacing_px: the mask radius in px (the chord between consecutive points), e.g.
            `PlaneCalibration.spacing_px(l_s, near_point_m)`. None: the largest chord for which
            N points fit on the visible centreline, so that point N lands at its far end (the
            centreline length / (N - 1), enlarged by the chord-vs-arc difference of the bends).
        config: detector settings; None for the defaults.

    Returns:
        A VfpResult with `points_px` of shape (N, 2).

    Raises:
        VfpError: the frame cannot be sampled; the subclass says why (NoFrameError,
            FrameFormatError, BlankFrameError, NoMarkerError, AmbiguousMarkerError, NoDloError,
            TooFewPointsError: see the module docstring).
        ValueError: bad arguments.
    """
    config = VfpConfig() if config is None else config
    config.validate()
    image = _check_image(image_bgr)
    if isinstance(num_points, bool) or not isinstance(num_points, (int, np.integer)):
        raise ValueError(f"num_points must be an integer, got {num_points!r}")
    if num_points < 2:
        raise ValueError(f"num_points must be at least 2, got {num_points}")
    if spacing_px is not None:
        spacing_px = float(spacing_px)
        if not (math.isfinite(spacing_px) and spacing_px > 0):
            raise ValueError(f"spacing_px must be a finite number > 0, got {spacing_px}")

    timings: dict[str, float] = {}
    clock = time.perf_counter()
    start_clock = clock

    def lap(name: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        timings[name] = now - clock
        clock = now

    _check_not_blank(image, config)
    marker_colour, marker = _find_marker(image, config)
    marker_mask = marker.mask
    lap("marker")
    dlo_mask, pieces, gray = _segment_dlo(image, marker_colour, config)
    if not pieces:
        raise NoDloError(
            "no cable found: nothing passes the DLO segmentation (threshold_method "
            f"{config.threshold_method!r}) outside the marker; check the thresholds",
            _canvas(image, marker_mask=marker_mask, message="no DLO: empty cable mask"),
        )
    lap("segmentation")
    skeleton_px, half_width = _thin(pieces, config)
    lap("thinning")
    path, gaps = _trace(skeleton_px, half_width, marker, dlo_mask, gray, image, config)
    path_length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    lap("path")
    if spacing_px is not None:
        points = _walk(path, spacing_px, num_points)
    elif path_length < num_points - 1:  # Under a pixel per segment: nothing to sample.
        spacing_px = path_length / (num_points - 1)
        points = path[:1]
    else:
        spacing_px = _fit_spacing(path, num_points, path_length)
        points = _walk(path, spacing_px, num_points)
    lap("sampling")
    timings["total"] = time.perf_counter() - start_clock
    result = VfpResult(
        points_px=points,
        spacing_px=float(spacing_px),
        marker_centroid_px=marker.centroid,
        path_px=path,
        path_length_px=path_length,
        skeleton_px=skeleton_px,
        gaps_bridged=gaps,
        marker_mask=marker_mask,
        dlo_mask=dlo_mask,
        timings=timings,
    )
    if len(points) < num_points:
        raise TooFewPointsError(
            f"only {len(points)} of {num_points} points at spacing {spacing_px:.2f} px fit on "
            f"the visible centreline ({path_length:.1f} px long from the marker): lower N or the "
            "spacing, or check that the whole cable is in view",
            debug_image(image, result, message=f"too few points: {len(points)}/{num_points}"),
            points,
            num_points,
        )
    return result


def _check_image(image) -> np.ndarray:
    """`image` as a contiguous (H, W, 3) uint8 BGR array, else NoFrameError or
    FrameFormatError."""
    if not isinstance(image, np.ndarray):
        raise FrameFormatError(f"image_bgr must be a numpy array, got {type(image).__name__}", None)
    if image.size == 0:
        raise NoFrameError(f"no frame: the image is empty (shape {image.shape})", None)
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] not in (3, 4):
        raise FrameFormatError(
            f"image_bgr must be an (H, W, 3) uint8 BGR or (H, W, 4) BGRA image, got "
            f"{image.dtype} {image.shape}",
            None,
        )
    if min(image.shape[:2]) < 16:
        raise FrameFormatError(
            f"image_bgr is too small: {image.shape[1]}x{image.shape[0]} px (at least 16x16)",
            None,
        )
    return np.ascontiguousarray(image[:, :, :3])


def _check_not_blank(image: np.ndarray, config: VfpConfig) -> None:
    """BlankFrameError if every channel of `image` is nearly constant."""
    if config.min_frame_std <= 0:
        return
    mean, std = cv2.meanStdDev(image)
    if float(std.max()) < config.min_frame_std:
        grey = float(mean.mean())
        raise BlankFrameError(
            f"blank frame: uniform at grey level {grey:.0f} (channel std {float(std.max()):.2f} "
            f"< min_frame_std = {config.min_frame_std}): lens covered, lights off or a dead "
            "camera",
            _canvas(image, message=f"blank frame (grey {grey:.0f})"),
        )


def _disc(diameter: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (int(diameter), int(diameter)))


@dataclasses.dataclass
class _Marker:
    """The marker blob: mask (uint8 0/255), centroid (u, v), boundary contour (K, 2) through
    its boundary pixels' centres, and median BGR colour."""

    mask: np.ndarray
    centroid: np.ndarray
    contour: np.ndarray
    bgr: np.ndarray


def _find_marker(image: np.ndarray, config: VfpConfig):
    """(mask of every marker-coloured pixel, the marker blob) or NoMarkerError."""
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
    colour = np.zeros(image.shape[:2], np.uint8)
    for h0, s0, v0, h1, s1, v1 in config.marker_hsv_ranges:
        colour |= cv2.inRange(hsv, np.array([h0, s0, v0]), np.array([h1, s1, v1]))
    if config.marker_open_px > 1:
        colour = cv2.morphologyEx(colour, cv2.MORPH_OPEN, _disc(config.marker_open_px))
    # The marker-coloured blob of largest area (outer contours: a blob's holes count as its),
    # and the runner-up, which must not be comparable.
    contours, _ = cv2.findContours(colour, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    blobs = [_filled(c) for c in sorted(contours, key=cv2.contourArea, reverse=True)[:2]]
    blobs.sort(key=lambda blob: blob[3], reverse=True)
    largest = blobs[0][3] if blobs else 0
    if largest < config.min_marker_area_px:
        raise NoMarkerError(
            f"no marker found: the largest marker-coloured blob has {largest} px, fewer than "
            f"min_marker_area_px = {config.min_marker_area_px} (HSV ranges "
            f"{config.marker_hsv_ranges})",
            _canvas(image, marker_mask=colour, message=f"no marker (largest blob {largest} px)"),
        )
    contour, (x, y), roi, _ = blobs[0]
    centroid = _centroid(roi, x, y)
    second = blobs[1][3] if len(blobs) > 1 else 0
    if second >= max(config.min_marker_area_px, config.marker_ambiguity_ratio * largest):
        other = _centroid(blobs[1][2], *blobs[1][1])
        raise AmbiguousMarkerError(
            f"ambiguous marker: two marker-coloured blobs of {largest} and {second} px at "
            f"({centroid[0]:.0f}, {centroid[1]:.0f}) and ({other[0]:.0f}, {other[1]:.0f}) px "
            f"(the second has over marker_ambiguity_ratio = {config.marker_ambiguity_ratio} "
            "of the first's area)",
            _canvas(image, marker_mask=colour, message="ambiguous marker: two blobs"),
            (largest, second),
            (centroid, other),
        )
    blob = np.zeros_like(colour)
    blob[y : y + roi.shape[0], x : x + roi.shape[1]] = roi
    contour = contour.reshape(-1, 2).astype(float)
    # The marker's own colour: of its pixels away from its edge, the most colourful quarter
    # (a blur mixes the edge, and anything lying on the marker, into the rest).
    inner = cv2.erode(roi, _disc(5))
    if not inner.any():
        inner = roi
    colours = image[y : y + roi.shape[0], x : x + roi.shape[1]][inner > 0].astype(float)
    chroma = np.linalg.norm(colours - colours.mean(axis=1, keepdims=True), axis=1)
    marker_bgr = np.median(colours[chroma >= np.percentile(chroma, 75)], axis=0)
    marker = _Marker(blob, centroid, contour, marker_bgr)
    return colour, marker


def _filled(contour):
    """(contour, (x, y) of its box, the filled blob in the box (uint8 0/255), its area px^2)."""
    x, y, w, h = cv2.boundingRect(contour)
    roi = np.zeros((h, w), np.uint8)
    cv2.drawContours(roi, [contour], 0, 255, cv2.FILLED, offset=(-x, -y))
    return contour, (x, y), roi, cv2.countNonZero(roi)


def _centroid(roi: np.ndarray, x: int, y: int) -> np.ndarray:
    """The (u, v) centroid of the blob `roi` whose box starts at (x, y)."""
    moments = cv2.moments(roi, binaryImage=True)
    return np.array([x + moments["m10"] / moments["m00"], y + moments["m01"] / moments["m00"]])


def _segment_dlo(image: np.ndarray, marker_colour: np.ndarray, config: VfpConfig):
    """(cable mask, its pieces, grey image).

    The mask (uint8 0/255) holds the components of at least min_dlo_area_px, marker colours
    excluded; pieces are (bounding-box slices, boolean mask in the box) per component; the grey
    image (cable dark) is pre-smoothed.
    """
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if config.dlo_polarity == "light":
        gray = 255 - gray
    if config.presmooth_px > 1:
        k = config.presmooth_px | 1
        gray = cv2.GaussianBlur(gray, (k, k), 0)
    method = config.threshold_method
    if method == "background":
        height, width = gray.shape
        small = cv2.resize(
            gray, (max(1, width // 4), max(1, height // 4)), interpolation=cv2.INTER_AREA
        )
        k = max(3, (config.background_kernel_px // 4) | 1)
        kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (k, k))
        background = cv2.morphologyEx(small, cv2.MORPH_CLOSE, kernel)
        background = cv2.blur(background, (k, k))
        background = cv2.resize(background, (width, height), interpolation=cv2.INTER_LINEAR)
        limit = cv2.convertScaleAbs(background, alpha=1.0 - config.dlo_contrast)
        mask = cv2.compare(gray, limit, cv2.CMP_LE)
    elif method == "fixed":
        _, mask = cv2.threshold(gray, config.dlo_threshold, 255, cv2.THRESH_BINARY_INV)
    elif method == "otsu":
        _, mask = cv2.threshold(gray, 0, 255, cv2.THRESH_BINARY_INV | cv2.THRESH_OTSU)
    else:
        mask = cv2.adaptiveThreshold(
            gray,
            255,
            cv2.ADAPTIVE_THRESH_MEAN_C,
            cv2.THRESH_BINARY_INV,
            config.adaptive_block_px | 1,
            config.adaptive_offset,
        )
    if config.edge_band_px > 0:
        edges = cv2.Canny(gray, config.canny_low, config.canny_high)
        mask &= cv2.dilate(edges, _disc(2 * config.edge_band_px + 1))
    if config.open_px > 1:
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, _disc(config.open_px))
    if config.close_px > 1:
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, _disc(config.close_px))
    excluded = marker_colour
    if config.marker_margin_px > 0:
        excluded = cv2.dilate(marker_colour, _disc(2 * config.marker_margin_px + 1))
    mask = cv2.bitwise_and(mask, cv2.bitwise_not(excluded))
    # Components: labels from connectedComponents, boxes from the (much cheaper) outer contours;
    # a component's pixel count is at most its box's area, so small boxes are skipped unread.
    _, labels = cv2.connectedComponents(mask, connectivity=8)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    kept = np.zeros_like(mask)
    pieces = []
    for contour in contours:
        x, y, w, h = cv2.boundingRect(contour)
        if w * h < config.min_dlo_area_px:
            continue
        u, v = contour[0, 0]
        box = (slice(y, y + h), slice(x, x + w))
        piece = labels[box] == labels[v, u]
        if np.count_nonzero(piece) >= config.min_dlo_area_px:
            kept[box][piece] = 255
            pieces.append((box, piece))
    return kept, pieces, gray


def _thin(pieces, config: VfpConfig):
    """(pixels, half width): the (u, v) of the one-pixel skeleton of the mask pieces as a
    (K, 2) int array, and the cable's half width in px (mask area / skeleton length / 2).

    Each piece is thinned inside its own bounding box: cv2.ximgproc.thinning sweeps its whole
    input once per iteration, so this costs a fraction of thinning the full frame.
    """
    thinning_type = THINNING_TYPES[config.thinning]
    pixels, area = [], 0
    for (rows, cols), piece in pieces:
        padded = np.pad(piece.astype(np.uint8) * 255, 1)
        thin = cv2.ximgproc.thinning(padded, thinningType=thinning_type)
        vs, us = np.nonzero(thin)
        pixels.append(np.column_stack([us - 1 + cols.start, vs - 1 + rows.start]))
        area += int(np.count_nonzero(piece))
    pixels = np.concatenate(pixels) if pixels else np.zeros((0, 2), np.int64)
    return pixels, max(0.5 * area / max(len(pixels), 1), 1.0)


def _trace(pixels, half_width, marker: _Marker, dlo_mask, gray, image, config: VfpConfig):
    """Order the skeleton `pixels` (K, 2) into the centreline from the marker.

    Returns (path (M, 2) float, number of gaps bridged on it).
    """
    contour, marker_mask = marker.contour, marker.mask
    if len(pixels) == 0:
        raise NoDloError(
            "no cable centreline: the cable mask thinned to nothing",
            _canvas(image, marker_mask=marker_mask, dlo_mask=dlo_mask, message="no centreline"),
        )
    count = len(pixels)
    # Pixel -> node index over the skeleton's bounding box, with a one-pixel border.
    us, vs = (pixels - (pixels.min(axis=0) - 1)).T
    shape = (int(vs.max()) + 2, int(us.max()) + 2)
    occupied = np.zeros(shape, bool)
    occupied[vs, us] = True
    index = np.full(shape, -1, np.int32)
    index[vs, us] = np.arange(count)
    rows, cols, weights = [], [], []
    for dv, du in _HALF_NEIGHBOURS:
        neighbour = index[vs + dv, us + du]
        ok = neighbour >= 0
        rows.append(np.flatnonzero(ok))
        cols.append(neighbour[ok])
        weights.append(np.full(ok.sum(), math.hypot(dv, du)))
    rows, cols, weights = np.concatenate(rows), np.concatenate(cols), np.concatenate(weights)
    graph = coo_matrix((weights, (rows, cols)), shape=(count, count)).tocsr()
    _, component = connected_components(graph, directed=False)

    # Skeleton ends: the neighbours form one contiguous run around the pixel (or none).
    ring = np.stack([occupied[vs + dv, us + du] for dv, du in _RING], axis=1)
    runs = (ring & ~np.roll(ring, 1, axis=1)).sum(axis=1)
    ends = np.flatnonzero(runs <= 1)
    bridges = _bridges(pixels, component, ends, config)
    if bridges:
        b_rows, b_cols, b_weights = zip(*bridges, strict=True)
        rows = np.concatenate([rows, b_rows])
        cols = np.concatenate([cols, b_cols])
        weights = np.concatenate([weights, b_weights])
        graph = coo_matrix((weights, (rows, cols)), shape=(count, count)).tocsr()
        _, component = connected_components(graph, directed=False)
    bridge_set = {frozenset((a, b)) for a, b, _ in bridges}

    # Start: of the skeleton pieces (bridges joined) that come within max_start_distance_px of
    # the marker's boundary the largest, and its pixel nearest the marker.
    distance, _ = cKDTree(contour).query(pixels.astype(float))
    near = np.flatnonzero(distance <= config.max_start_distance_px)
    if near.size == 0:
        raise NoDloError(
            f"no cable starts at the marker: the nearest centreline pixel is "
            f"{distance.min():.1f} px from it, more than max_start_distance_px = "
            f"{config.max_start_distance_px}",
            _canvas(
                image,
                marker_mask=marker_mask,
                dlo_mask=dlo_mask,
                skeleton_px=pixels,
                message="no DLO at the marker",
            ),
        )
    sizes = np.bincount(component)
    piece = component[near][np.argmax(sizes[component[near]])]
    near = near[component[near] == piece]
    start = int(near[np.argmin(distance[near])])
    lengths, predecessors = dijkstra(graph, directed=False, indices=start, return_predecessors=True)
    lengths[~np.isfinite(lengths)] = -1.0
    node = int(np.argmax(lengths))
    order = [node]
    while node != start:
        node = int(predecessors[node])
        order.append(node)
    order.reverse()
    on_bridge = [frozenset(pair) in bridge_set for pair in zip(order, order[1:], strict=False)]
    raw = pixels[order].astype(float)
    if any(on_bridge):
        # Drop the skeleton's end artefacts (hooks, forks) next to each bridged gap, so that the
        # path crosses the gap on a straight line between clean stretches of centreline.
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(raw, axis=0), axis=1))])
        keep = np.ones(len(raw), bool)
        trim = half_width + 2.0
        for k in np.flatnonzero(on_bridge):
            keep &= ~((arc > arc[k] - trim) & (arc < arc[k + 1] + trim))
        keep[[0, -1]] = True
        raw = raw[keep]
    gaps = int(sum(on_bridge))
    path = _smooth(_resample(raw, 1.0), config.path_smoothing_px)
    if config.refine_centreline:
        path = _refine_centreline(path, half_width, gray, config)
    path = _straighten_end(path, config)
    path = _attach_start(path, marker, image, half_width, config)
    return path, gaps


def _bridges(pixels, component, ends, config: VfpConfig) -> list[tuple[int, int, float]]:
    """Graph edges (a, b, length) between facing skeleton ends of different pieces."""
    if config.gap_bridge_px <= 0 or len(ends) < 2:
        return []
    end_points = pixels[ends].astype(float)
    pairs = cKDTree(end_points).query_pairs(config.gap_bridge_px, output_type="ndarray")
    pairs = pairs[component[ends[pairs[:, 0]]] != component[ends[pairs[:, 1]]]]
    if len(pairs) == 0:
        return []
    tree = cKDTree(pixels)
    cos_limit = math.cos(math.radians(config.gap_bridge_angle_deg))
    outward = {}
    for e in np.unique(pairs):
        # The end's direction from the skeleton 3-12 px back (thinning leaves hooks at ends).
        node = ends[e]
        near = np.array(tree.query_ball_point(pixels[node], 12.0), dtype=np.int64)
        near = near[component[near] == component[node]]
        far = np.linalg.norm(pixels[near] - pixels[node], axis=1) >= 3.0
        if far.any():
            near = near[far]
        out = pixels[node] - pixels[near].mean(axis=0)
        norm = np.linalg.norm(out)
        outward[e] = out / norm if norm > 0.5 else None
    bridges = []
    for a, b in pairs:
        gap = end_points[b] - end_points[a]
        length = float(np.linalg.norm(gap))
        if length > 2.5:
            direction = gap / length
            out_a, out_b = outward[a], outward[b]
            if out_a is None or out_b is None:
                continue
            if out_a @ direction < cos_limit or -(out_b @ direction) < cos_limit:
                continue
        bridges.append((int(ends[a]), int(ends[b]), length))
    return bridges


def _refine_centreline(path, half_width, gray, config: VfpConfig) -> np.ndarray:
    """Move each path point across the cable to the midpoint of the cable's two edges.

    A one-pixel skeleton cannot be centred on a cable of even pixel width. The grey profile
    along the path's normal (over the cable's half width `half_width` plus a margin) locates
    both edges to a fraction of a pixel: where the darkness below the table level falls to
    half its value at the centre. Where one edge is missing within reach (a spur, an object
    touching the cable) the other edge and the cable's median width place the centre; where
    both are, the point stays where the skeleton put it.
    """
    if len(path) < 5:
        return path
    step = 0.5
    reach = half_width + 2.5
    offsets = np.arange(-reach, reach + 1e-9, step)
    tangent = np.gradient(path, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    samples = path[:, None, :] + offsets[None, :, None] * normal[:, None, :]
    profile = cv2.remap(
        gray.astype(np.float32),
        samples[..., 0].astype(np.float32),
        samples[..., 1].astype(np.float32),
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REPLICATE,
    )
    table = np.maximum(profile[:, :3].mean(axis=1), profile[:, -3:].mean(axis=1))
    darkness = table[:, None] - profile
    middle = len(offsets) // 2
    half = 0.5 * darkness[:, middle - 1 : middle + 2].max(axis=1)
    below = darkness < half[:, None]
    # Nearest sample below half darkness on each side of the middle, then the crossing between
    # it and its inner neighbour by linear interpolation.
    left_below = below[:, middle - 1 :: -1]
    right_below = below[:, middle + 1 :]
    left = middle - 1 - left_below.argmax(axis=1)
    right = middle + 1 + right_below.argmax(axis=1)
    dark = half > 4.0
    has_left = left_below.any(axis=1) & dark
    has_right = right_below.any(axis=1) & dark
    rows = np.arange(len(path))

    def crossing(outer, inner):
        d_out, d_in = darkness[rows, outer], darkness[rows, inner]
        with np.errstate(invalid="ignore", divide="ignore"):
            fraction = np.clip((half - d_out) / (d_in - d_out), 0.0, 1.0)
        return offsets[outer] + fraction * (offsets[inner] - offsets[outer])

    left_edge = crossing(left, np.minimum(left + 1, middle))
    right_edge = crossing(right, np.maximum(right - 1, middle))
    both = has_left & has_right
    shift = np.zeros(len(path))
    shift[both] = 0.5 * (left_edge + right_edge)[both]
    if both.sum() >= 5:
        # Where one edge is hidden (a spur, an object touching the cable) the other one and the
        # cable's median width place the centre.
        width = float(np.median((right_edge - left_edge)[both]))
        only_left, only_right = has_left & ~has_right, has_right & ~has_left
        shift[only_left] = left_edge[only_left] + 0.5 * width
        shift[only_right] = right_edge[only_right] - 0.5 * width
    shift = np.where(np.isfinite(shift), np.clip(shift, -1.5, 1.5), 0.0)
    return _smooth(path + shift[:, None] * normal, config.path_smoothing_px)


def _resample(path: np.ndarray, step: float) -> np.ndarray:
    """The polyline `path` resampled at `step` px of arc length (ends kept)."""
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    if arc[-1] <= step:
        return path[[0, -1]] if len(path) > 1 else path
    s = np.append(np.arange(0.0, arc[-1], step), arc[-1])
    return np.column_stack([np.interp(s, arc, path[:, 0]), np.interp(s, arc, path[:, 1])])


def _smooth(path: np.ndarray, half_width: float) -> np.ndarray:
    """Moving average along the path, the window shrinking symmetrically at the two ends."""
    h = int(round(half_width))
    if h <= 0 or len(path) < 3:
        return path
    count = len(path)
    cumulative = np.vstack([np.zeros((1, 2)), np.cumsum(path, axis=0)])
    i = np.arange(count)
    half = np.minimum(np.minimum(i, count - 1 - i), h)
    return (cumulative[i + half + 1] - cumulative[i - half]) / (2 * half + 1)[:, None]


def _straighten_end(path: np.ndarray, config: VfpConfig) -> np.ndarray:
    """Replace the path's last `end_fit_skip_px` by the straight continuation, as long, of the
    line fitted to the `end_fit_length_px` before them.

    A one-pixel skeleton ends in a hook about the cable's half width long (the thinning of a
    round end keeps an off-axis pixel), which the refinement across the cable cannot centre
    there; the far end is found along the cable's own line instead.
    """
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    skip = config.end_fit_skip_px
    cut = arc[-1] - skip
    window = (arc >= cut - config.end_fit_length_px) & (arc < cut)
    if skip <= 0 or window.sum() < 5:
        return path
    fit = path[window]
    _, _, vt = np.linalg.svd(fit - fit.mean(axis=0))
    direction = vt[0] if vt[0] @ (fit[-1] - fit[0]) > 0 else -vt[0]
    kept = path[arc < cut]
    steps = np.append(
        np.arange(1.0, arc[-1] - arc[len(kept) - 1], 1.0), arc[-1] - arc[len(kept) - 1]
    )
    return np.vstack([kept, kept[-1] + steps[:, None] * direction])


def _attach_start(
    path: np.ndarray, marker: _Marker, image, half_width: float, config: VfpConfig
) -> np.ndarray:
    """Replace the path's first `start_fit_skip_px` by its continuation to the cable's end at
    the marker.

    A line (or with `start_fit_quadratic` a parabola, in the frame of the chord) is fitted to
    the next `start_fit_length_px` of the path and followed back into the marker, to where the
    cable's share of the colour along it falls to half its share on the cable (`_cable_end`).
    Without a clear crossing the end is half a pixel outside the marker contour (which runs
    through its boundary pixels' centres); if the continuation misses the marker, the path is
    kept.
    """
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    skip, length = config.start_fit_skip_px, config.start_fit_length_px
    window = (arc >= skip) & (arc <= skip + length)
    if window.sum() < 5:
        return path
    fit = path[window]
    centre = fit.mean(axis=0)
    _, _, vt = np.linalg.svd(fit - centre)
    direction = vt[0] if vt[0] @ (fit[-1] - fit[0]) > 0 else -vt[0]
    normal = np.array([-direction[1], direction[0]])
    along, across = (fit - centre) @ direction, (fit - centre) @ normal
    coefficients = np.polyfit(along, across, 2 if config.start_fit_quadratic else 1)

    def continuation(t):
        """The fitted curve at `t` px back from the window's centre (t > 0 towards the marker)."""
        t = np.asarray(t, float)
        return centre - t[..., None] * direction + np.polyval(coefficients, -t)[..., None] * normal

    # Where the straight continuation meets the marker contour's edges a -> b.
    back = -direction
    a = marker.contour
    edge = np.roll(a, -1, axis=0) - a
    offset = a - centre
    denominator = back[0] * edge[:, 1] - back[1] * edge[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (offset[:, 0] * edge[:, 1] - offset[:, 1] * edge[:, 0]) / denominator
        s = (offset[:, 0] * back[1] - offset[:, 1] * back[0]) / denominator
    hit = (np.abs(denominator) > 1e-12) & (t > 0) & (s >= 0) & (s <= 1)
    if not hit.any():
        return path
    t_contour = float(t[hit].min())
    # The table beside the fitted stretch, clear of the cable's blurred edges and the marker.
    beside = np.vstack([fit + side * (2.0 * half_width + 3.0) * normal for side in (-1.0, 1.0)])
    table = _colours_at(image, beside)[~_inside(marker.mask, beside)]
    t_exit = None
    if len(table):
        # Through the whole marker: a cable lying on it ends inside it.
        t_far = float(t[hit].max()) + 1.0
        t_exit = _cable_end(image, continuation, t_far, marker.bgr, np.median(table, axis=0))
    if t_exit is None:
        t_exit = t_contour - 0.5
    if t_exit <= 0 or t_exit > skip + length + config.max_start_distance_px:
        return path
    rest = path[arc >= skip]
    t_rest = -float((rest[0] - centre) @ direction)
    lead = np.linspace(t_exit, t_rest, max(int(t_exit - t_rest), 1) + 1)[:-1]
    return np.vstack([continuation(lead), rest])


def _colours_at(image, points: np.ndarray) -> np.ndarray:
    """(K, 3) float BGR of `image` at the sub-pixel (u, v) `points`, bilinear."""
    return (
        cv2.remap(
            image,
            points[:, 0].astype(np.float32)[None, :],
            points[:, 1].astype(np.float32)[None, :],
            cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_REPLICATE,
        )
        .reshape(-1, 3)
        .astype(float)
    )


def _inside(mask: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Whether each (u, v) point's pixel is set in `mask` (points off the image are not)."""
    u, v = np.rint(points).astype(int).T
    ok = (u >= 0) & (v >= 0) & (u < mask.shape[1]) & (v < mask.shape[0])
    inside = np.zeros(len(points), bool)
    inside[ok] = mask[v[ok], u[ok]] > 0
    return inside


def _cable_end(image, curve, t_max, marker_bgr, table_bgr) -> float | None:
    """The t in [0, t_max] px where the cable's share of the colour along `curve(t)` first falls
    to half its share at t <= 4 px (on the cable), or None.

    Each colour is unmixed into the cable's, the marker's and the table's (least squares, the
    shares summing to 1), the cable's being the median colour at t <= 4 px. A blur mixes the
    three linearly, so the half-share crossing stays at the cable's end, also where a blur
    wider than the cable lets the marker's colour show through a cable lying on it.
    """
    steps = np.arange(0.0, t_max, 0.25)
    colours = _colours_at(image, curve(steps))
    table = np.asarray(table_bgr, float)
    cable = np.median(colours[steps <= 4.0], axis=0)
    to_cable, to_marker = cable - table, np.asarray(marker_bgr, float) - table
    # The marker must stand out from every mix of cable and table (20 grey levels off the line).
    off_line = to_marker - (to_marker @ to_cable) / max(to_cable @ to_cable, 1e-9) * to_cable
    if off_line @ off_line < 20.0**2 or to_cable @ to_cable < 20.0**2:
        return None
    shares, *_ = np.linalg.lstsq(np.column_stack([to_cable, to_marker]), (colours - table).T)
    share = np.convolve(shares[0], np.ones(3) / 3, mode="same")
    below = np.flatnonzero(share[1:-1] <= 0.5) + 1
    if below.size == 0:
        return None
    k = int(below[0])
    f0, f1 = share[k - 1], share[k]
    return float(steps[k - 1] + (f0 - 0.5) / (f0 - f1) * (steps[k] - steps[k - 1]))


def _walk(path: np.ndarray, radius: float, num_points: int) -> np.ndarray:
    """Slide the circle of `radius` along `path`: up to N points, each at chord `radius`.

    From the current point, the next is the first crossing of the circle by the polyline
    ahead (searched in growing windows of path vertices).
    """
    points = [path[0]]
    last = path[0]
    segment = 0  # `last` lies on the segment path[segment] -> path[segment + 1].
    count = len(path)
    radius_squared = radius * radius
    for _ in range(1, num_points):
        if segment + 1 >= count:
            break
        window = int(2 * radius) + 16
        while True:
            stop = min(segment + 1 + window, count)
            offsets = path[segment + 1 : stop] - last
            outside = np.einsum("ij,ij->i", offsets, offsets) >= radius_squared
            first = int(outside.argmax())
            if outside[first] or stop == count:
                break
            window *= 4
        if not outside[first]:
            break
        end = segment + 1 + first
        start = last if first == 0 else path[end - 1]
        last = start + circle_crossing(start, path[end], last, radius) * (path[end] - start)
        points.append(last)
        segment = end - 1
    return np.array(points)


def _fit_spacing(path: np.ndarray, num_points: int, path_length: float) -> float:
    """The chord for which point N lands at the path's far end.

    Solves |end - p_{N-1}(r)| = r for r (Brent's method; p_{N-1}(r) is the (N-1)-th point at
    chord r); r is at most path_length / (N - 1), since chords are no longer than arcs.
    """
    end = path[-1]

    def residual(radius: float) -> float:
        points = _walk(path, radius, num_points - 1)
        if len(points) < num_points - 1:
            return -radius
        return float(np.hypot(*(end - points[-1]))) - radius

    high = path_length / (num_points - 1)
    if high <= 0:
        return 1e-9
    if residual(high) >= 0:
        return high
    low = high
    for _ in range(50):
        low *= 0.5
        if residual(low) > 0:
            break
    else:
        return high
    radius = brentq(residual, low, high, xtol=1e-6)
    # The root may sit a rounding error beyond the end: step back until all N points fit.
    for shrink in (0.0, 1e-9, 1e-6, 1e-4):
        candidate = radius * (1.0 - shrink)
        if len(_walk(path, candidate, num_points)) == num_points:
            return candidate
    return radius


# Diagnostics.


def _canvas(
    image,
    *,
    marker_mask=None,
    dlo_mask=None,
    skeleton_px=None,
    path_px=None,
    points_px=None,
    spacing_px=None,
    marker_centroid_px=None,
    message=None,
) -> np.ndarray:
    """The frame with whatever was found drawn over it (BGR uint8)."""
    canvas = image.copy()
    if dlo_mask is not None:
        on = dlo_mask > 0
        canvas[on] = (0.5 * canvas[on] + 0.5 * np.array([60, 200, 60])).astype(np.uint8)
    if marker_mask is not None:
        on = marker_mask > 0
        canvas[on] = (0.4 * canvas[on] + 0.6 * np.array([255, 60, 255])).astype(np.uint8)
    if skeleton_px is not None and len(skeleton_px):
        canvas[skeleton_px[:, 1], skeleton_px[:, 0]] = (0, 255, 255)
    if path_px is not None and len(path_px) > 1:
        path = [np.round(path_px * 16).astype(np.int32)]
        cv2.polylines(canvas, path, False, (0, 140, 255), 1, cv2.LINE_AA, shift=4)
    if marker_centroid_px is not None:
        centre = tuple(int(round(c)) for c in marker_centroid_px)
        cv2.drawMarker(canvas, centre, (255, 255, 255), cv2.MARKER_CROSS, 12, 2)
    if points_px is not None:
        for k, point in enumerate(points_px):
            centre = tuple(int(round(c * 16)) for c in point)
            if spacing_px is not None and k < len(points_px):
                radius = int(round(spacing_px * 16))
                cv2.circle(canvas, centre, radius, (255, 255, 0), 1, cv2.LINE_AA, shift=4)
            cv2.circle(canvas, centre, 4 * 16, (0, 0, 255), -1, cv2.LINE_AA, shift=4)
            label = (int(round(point[0])) + 6, int(round(point[1])) - 6)
            cv2.putText(canvas, str(k + 1), label, cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 3)
            cv2.putText(
                canvas, str(k + 1), label, cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1
            )
    if message:
        cv2.rectangle(canvas, (0, 0), (canvas.shape[1], 22), (0, 0, 0), -1)
        cv2.putText(canvas, message, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 255), 1)
    return canvas


def debug_image(image_bgr: np.ndarray, result: VfpResult, message: str | None = None):
    """The frame with the VFP's work drawn over it, as a BGR uint8 image.

    Cable mask green, marker magenta, skeleton pixels yellow, the ordered centreline orange,
    each point's mask circle cyan, the points red and numbered from 1, the marker centroid a
    white cross; `message`, if given, in a banner at the top.
    """
    image = _check_image(image_bgr)
    return _canvas(
        image,
        marker_mask=result.marker_mask,
        dlo_mask=result.dlo_mask,
        skeleton_px=result.skeleton_px,
        path_px=result.path_px,
        points_px=result.points_px,
        spacing_px=result.spacing_px,
        marker_centroid_px=result.marker_centroid_px,
        message=message,
    )


# Command-line function.


def vfp_command(
    image_path,
    num_points: int,
    spacing_px: float | None = None,
    calibration_path=None,
    json_out=None,
    debug_out=None,
    config: VfpConfig | None = None,
    image: np.ndarray | None = None,
) -> dict:
    """Run the VFP on an image file: the library side of a `dlo-drake vfp` command.

    Args:
        image_path: the frame (any format cv2.imread reads: PNG, JPEG...); with `image`, only
            its name in the output and the messages (e.g. a frame source's URI).
        num_points: N >= 2.
        spacing_px: mask radius in px; None: the centreline length rule of `detect`.
        calibration_path: a `PlaneCalibration` YAML file; adds `points_m`.
        json_out: where to write the result as JSON, or None.
        debug_out: where to write the debug image (also on a VfpError, then with the error's
            diagnostic image), or None.
        config: detector settings; None for the defaults.
        image: the frame as an (H, W, 3) uint8 BGR array already read (e.g. by
            `dlo_drake.perception.frame_sources.read_frame`), or None to read `image_path`.

    Returns:
        {"image": str, "num_points": N, "points_px": [[u, v], ...] (N x 2, px, (column, row)),
        "spacing_px": float, "marker_centroid_px": [u, v], "path_length_px": float,
        "timings": {stage: seconds}, and with a calibration "points_m": [[x, y], ...] (table m)
        and "spacing_m": the mean chord in m}.

    Raises:
        VfpInputError: the image is missing or unreadable, or a bad argument.
        CalibrationError: a bad calibration file (message names file and field).
        VfpError: detection failed (NoMarkerError, NoDloError, TooFewPointsError...).
    """
    from dlo_drake.perception.calibration import PlaneCalibration

    path = str(image_path)
    if image is None:
        if not Path(path).is_file():
            raise VfpInputError(f"{path}: no such image file")
        image = cv2.imread(path, cv2.IMREAD_COLOR)
        if image is None:
            raise VfpInputError(f"{path}: cannot read the file as an image")
    calibration = None if calibration_path is None else PlaneCalibration.load(calibration_path)
    try:
        result = detect(image, num_points, spacing_px, config)
    except VfpError as error:
        if debug_out is not None and error.debug_image is not None:
            _write_image(debug_out, error.debug_image)
        raise
    except ValueError as error:
        if isinstance(error, VfpError):
            raise
        raise VfpInputError(f"{path}: {error}") from None
    output = {
        "image": path,
        "num_points": int(num_points),
        "points_px": result.points_px.tolist(),
        "spacing_px": result.spacing_px,
        "marker_centroid_px": result.marker_centroid_px.tolist(),
        "path_length_px": result.path_length_px,
        "timings": result.timings,
    }
    if calibration is not None:
        points_m = calibration.to_metres(result.points_px)
        output["points_m"] = points_m.tolist()
        output["spacing_m"] = float(np.linalg.norm(np.diff(points_m, axis=0), axis=1).mean())
    if json_out is not None:
        try:
            Path(json_out).write_text(json.dumps(output, indent=2) + "\n")
        except OSError as error:
            raise VfpInputError(f"{json_out}: cannot write the JSON output: {error}") from None
    if debug_out is not None:
        _write_image(debug_out, debug_image(image, result))
    return output


def _write_image(path, image: np.ndarray) -> None:
    """cv2.imwrite that raises VfpInputError instead of returning False."""
    try:
        ok = cv2.imwrite(str(path), image)
    except cv2.error as error:
        raise VfpInputError(f"{path}: cannot write the debug image: {error}") from None
    if not ok:
        raise VfpInputError(f"{path}: cannot write the debug image (unknown extension?)")
