"""Virtual feature points (VFP): N points along a DLO in a top-view image (docs/method.md, VFP).

The algorithm of Almaghout & Klimchik (2022b), as summarised in the paper's section 7.1:

1. Marker: colour segmentation (HSV) finds the colour-marked tool of gripper 1, which clamps the
   DLO's first point c_1. The largest marker-coloured blob wins, unless a second one is
   comparable (`marker_ambiguity_ratio` of its area): then the marker is ambiguous.
2. DLO: the cable is segmented (default: where the frame's colour differs from the table's,
   the table estimated from the frame itself by a median wider than the cable, so uneven
   light, the table's edge and large objects do not count, and a dark, coloured or light
   cable all do; grey-level thresholds and the paper's edge filter are options; or a mask
   from another segmenter, `dlo_mask`), then cleaned by morphology (opening removes noise,
   closing bridges small gaps). Marker-coloured pixels never count as cable.
3. Centreline: Guo-Hall thinning (1992; `cv2.ximgproc.thinning`'s, pixel for pixel, on the
   mask's border only: `vfp_thinning`) gives a one-pixel skeleton.
4. Path: the skeleton pixels become a graph (8-neighbours, plus "bridges" between skeleton
   ends of different pieces that face each other across a gap of up to `gap_bridge_px`). The
   walk starts at the skeleton pixel nearest the marker; the centreline is the longest
   shortest path from there (Dijkstra), which leaves spurs and distractors out and orders the
   pixels. It is resampled at 1 px, smoothed, and each sample is moved across the cable to the
   midpoint of its two edges in the grey image: sub-pixel accuracy (a one-pixel skeleton alone
   is off-centre by half a pixel on an even-width cable). At the far end the path is cut
   before an object that segments with the cable (a colour or width change along it: a
   ferrule, a connector's boot), and otherwise pulled back to half the cable's width inside
   its visible end, where the centreline (the medial axis of the cable's outline) ends; the
   widths are read across the cable in the image, so a shadow or halo that widens or
   lengthens the mask does not move the end. Where the path comes within the cable's half
   width (+ 2 px) of the frame's border it is cut: the cable runs out of view there, and its
   end, not seen, is not pulled back.
5. Start point (point 1): the tool covers the cable near its clamp, so c_1 itself is not
   visible. Point 1 is where the visible centreline, continued along its tangent (fitted
   where the path lies on the cable: a shadow by the tool does not draw it off), meets the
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
marker (`NoDloError`); too short a centreline (`TooFewPointsError`); a centreline that may
not be the cable's (`DoubtfulCentrelineError`: a touching object, the mask widening off the
cable, a jump to another piece; `dlo_drake.perception.vfp_doubts`). Each carries a BGR
diagnostic image in `error.debug_image` (None when there is no image to draw on); OpenCV
exceptions never escape. Bad arguments (N, spacing) raise ValueError, a bad config
VfpConfigError.

Modules: `vfp_config` (settings, VFP.yaml), `vfp_errors`, `vfp_segmentation` (marker, cable
mask), `vfp_thinning`, `vfp_path` (centreline), `vfp_doubts`, `vfp_debug` (drawings), `vfp_io`
(files, the `dlo-drake vfp` command's library side); this module's names are the public API.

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
import math
import time

import numpy as np

from dlo_drake.perception import vfp_path
from dlo_drake.perception.vfp_config import (
    THINNING_TYPES,
    THRESHOLD_METHODS,
    VfpConfig,
    VfpConfigError,
    load_vfp_config,
    vfp_config_from_dict,
)
from dlo_drake.perception.vfp_debug import canvas, debug_image
from dlo_drake.perception.vfp_errors import (
    AmbiguousMarkerError,
    AmbiguousStartError,
    BlankFrameError,
    CentrelineJumpError,
    DoubtfulCentrelineError,
    FrameFormatError,
    LeavesCableError,
    NoDloError,
    NoFrameError,
    NoMarkerError,
    TooFewPointsError,
    TouchingObjectError,
    VfpError,
    VfpInputError,
    check_image,
)
from dlo_drake.perception.vfp_segmentation import (
    check_not_blank,
    find_marker,
    given_mask_pieces,
    reachable_pieces,
    segment_dlo,
)
from dlo_drake.perception.vfp_spacing import fit_spacing, walk

__all__ = [
    "THINNING_TYPES",
    "THRESHOLD_METHODS",
    "AmbiguousMarkerError",
    "AmbiguousStartError",
    "BlankFrameError",
    "CentrelineJumpError",
    "DoubtfulCentrelineError",
    "FrameFormatError",
    "LeavesCableError",
    "NoDloError",
    "NoFrameError",
    "NoMarkerError",
    "TooFewPointsError",
    "TouchingObjectError",
    "VfpConfig",
    "VfpConfigError",
    "VfpError",
    "VfpInputError",
    "VfpResult",
    "debug_image",
    "detect",
    "load_vfp_config",
    "vfp_command",
    "vfp_config_from_dict",
]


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


def detect(
    image_bgr: np.ndarray,
    num_points: int,
    spacing_px: float | None = None,
    config: VfpConfig | None = None,
    dlo_mask: np.ndarray | None = None,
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
        dlo_mask: `(H, W)` a cable mask from another segmenter (non-zero on the cable, e.g. a
            learned one's) in place of the segmentation; None: segment the frame.

    Returns:
        A VfpResult with `points_px` of shape (N, 2).

    Raises:
        VfpError: the frame cannot be sampled; the subclass says why (NoFrameError,
            FrameFormatError, BlankFrameError, NoMarkerError, AmbiguousMarkerError, NoDloError,
            TooFewPointsError, DoubtfulCentrelineError: see the module docstring).
        VfpConfigError: a bad config.
        ValueError: bad arguments.
    """
    config = VfpConfig() if config is None else config
    config.validate()
    image = check_image(image_bgr)
    if isinstance(num_points, bool) or not isinstance(num_points, (int, np.integer)):
        raise ValueError(f"num_points must be an integer, got {num_points!r}")
    if num_points < 2:
        raise ValueError(f"num_points must be at least 2, got {num_points}")
    if spacing_px is not None:
        spacing_px = float(spacing_px)
        if not (math.isfinite(spacing_px) and spacing_px > 0):
            raise ValueError(f"spacing_px must be a finite number > 0, got {spacing_px}")
    if dlo_mask is not None:
        dlo_mask = np.asarray(dlo_mask)
        if dlo_mask.shape[:2] != image.shape[:2] or dlo_mask.ndim not in (2, 3):
            raise ValueError(
                f"dlo_mask must be an (H, W) mask of the frame's {image.shape[1]}x"
                f"{image.shape[0]} px, got shape {dlo_mask.shape}"
            )
        if dlo_mask.ndim == 3:
            dlo_mask = dlo_mask.max(axis=2)

    timings: dict[str, float] = {}
    clock = time.perf_counter()
    start_clock = clock

    def lap(name: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        timings[name] = now - clock
        clock = now

    check_not_blank(image, config)
    marker_colour, marker = find_marker(image, config)
    marker_mask = marker.mask
    lap("marker")
    if dlo_mask is None:
        dlo_mask, pieces, gray, table = segment_dlo(image, marker_colour, config)
    else:
        dlo_mask, pieces, gray, table = given_mask_pieces(dlo_mask, marker_colour, config)
    if not pieces:
        raise NoDloError(
            "no cable found: nothing passes the DLO segmentation (threshold_method "
            f"{config.threshold_method!r}) outside the marker; check the thresholds",
            canvas(image, marker_mask=marker_mask, message="no DLO: empty cable mask"),
        )
    lap("segmentation")
    pieces = reachable_pieces(pieces, marker.contour, config)
    if not pieces:
        raise NoDloError(
            "no cable starts at the marker: no part of the cable mask is within "
            f"max_start_distance_px = {config.max_start_distance_px} of it",
            canvas(
                image, marker_mask=marker_mask, dlo_mask=dlo_mask, message="no DLO at the marker"
            ),
        )
    skeleton_px, half_width = vfp_path.thin(pieces, config)
    lap("thinning")
    path, gaps = vfp_path.trace(
        skeleton_px, half_width, marker, dlo_mask, gray, table, image, config
    )
    path_length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    lap("path")
    if spacing_px is not None:
        points = walk(path, spacing_px, num_points)
    elif path_length < (num_points - 1) * max(config.min_spacing_px, 1.0):
        # Under min_spacing_px per segment: no cable to sample.
        spacing_px = path_length / (num_points - 1)
        points = path[:1]
    else:
        spacing_px = fit_spacing(path, num_points, path_length)
        points = walk(path, spacing_px, num_points)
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


from dlo_drake.perception.vfp_io import vfp_command  # noqa: E402  (it imports `detect`)
