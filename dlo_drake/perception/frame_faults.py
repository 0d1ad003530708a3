"""Camera frame faults for reliability tests: noise, motion blur, an occluded cable, a second
marker-coloured blob, and frames that are dropped, missing or black.

`FrameFaults` is the scenario's description (plain fields, loadable with Drake's yaml);
`apply_frame_faults` is the pure function that faults one RGBA frame; `FrameFaultInjector` is
the LeafSystem between a camera's ``color_image`` and the VFP.

A dropped or missing frame is an empty (0 x 0) image, the contract for "no frame arrived"
(`dlo_drake.perception.vfp.NoFrameError`). Faults act in this order: the scene (occlusion, the
second marker), the optics (motion blur), the sensor (noise); then a black, dropped or missing
frame replaces the whole image.

Deterministic: frame k is the one at time k * frame_period (k = round(t / frame_period)), and
every random draw for it comes from the seed and k alone, so re-evaluating a port or rerunning
a scenario gives the same frames.
"""

import dataclasses
import math

import cv2
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U
from scipy.spatial import cKDTree

from dlo_drake.perception.calibration import PlaneCalibration
from dlo_drake.perception.vfp_sampling import arc_length

# The rendered marker's colour (dlo_drake.perception.camera's red disk under the scene light).
DISTRACTOR_RGB = (230, 13, 13)

# Independent random streams per frame.
_DROP, _BLACK, _NOISE, _PLACEMENT = range(4)


@dataclasses.dataclass
class FrameFaults:
    """Faults injected into camera frames (`shape_source: !Camera {faults: {...}}`).

    All zero (the defaults): frames pass unchanged.
    """

    noise_sigma: float = 0.0  # Gaussian noise per channel, grey levels (of 0..255).
    blur_px: float = 0.0  # Motion blur: length of the streak, px (0: none).
    blur_deg: float = 0.0  # Motion blur direction, deg from the image's u axis towards v.
    occlusion: float = 0.0  # Fraction 0..1 of the cable's length hidden, centred on its
    # middle, by a table-coloured band (as if something lay over it).
    second_marker: float = 0.0  # A marker-coloured disc off the cable, of this radius as a
    # fraction of the marker's (0: none; 1: as large as the marker).
    drop_fraction: float = 0.0  # Fraction 0..1 of frames dropped (an empty image).
    black_fraction: float = 0.0  # Fraction 0..1 of frames all black (exposure failed).
    gaps: list[list[float]] = dataclasses.field(default_factory=list)  # [[start, duration]]
    # in s: no frames (empty images) from start for duration.
    start_s: float = 0.0  # Time from which every fault but `gaps` acts, s.
    seed: int = 0  # Seed of every random draw (an integer >= 0).


def frame_faults_problem(faults: FrameFaults, field_prefix: str) -> str | None:
    """The first bad field of `faults` as one line ("<prefix>.<field>: expected ..., got ..."),
    or None when all are valid."""

    def number(value) -> bool:
        return (
            isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
        )

    def problem(field: str, expected: str, value) -> str:
        return f"{field_prefix}.{field}: expected {expected}, got {value!r}"

    for name in ("noise_sigma", "blur_px", "second_marker", "start_s"):
        value = getattr(faults, name)
        if not (number(value) and value >= 0):
            return problem(name, "a finite number >= 0", value)
    if not number(faults.blur_deg):
        return problem("blur_deg", "a finite number (deg)", faults.blur_deg)
    for name in ("occlusion", "drop_fraction", "black_fraction"):
        value = getattr(faults, name)
        if not (number(value) and 0 <= value <= 1):
            return problem(name, "a number in [0, 1]", value)
    for index, gap in enumerate(faults.gaps):
        if not (len(gap) == 2 and all(number(v) for v in gap) and gap[0] >= 0 and gap[1] > 0):
            return problem(f"gaps[{index}]", "[start_s >= 0, duration_s > 0]", list(gap))
    seed = faults.seed
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        return problem("seed", "an integer >= 0", seed)
    return None


def frame_index(time: float, frame_period: float) -> int:
    """k of the frame at `time` s: round(time / frame_period)."""
    return int(round(time / frame_period))


def _rng(seed: int, *keys: int) -> np.random.Generator:
    return np.random.default_rng([int(seed), *keys])


def frame_outcome(faults: FrameFaults, time: float, frame_period: float) -> str:
    """What arrives at `time` s: "missing" (in a gap), "dropped", "black", or "frame"."""
    if any(start <= time < start + duration for start, duration in faults.gaps):
        return "missing"
    if time < faults.start_s:
        return "frame"
    k = frame_index(time, frame_period)
    if faults.drop_fraction > 0 and _rng(faults.seed, k, _DROP).random() < faults.drop_fraction:
        return "dropped"
    if faults.black_fraction > 0 and _rng(faults.seed, k, _BLACK).random() < faults.black_fraction:
        return "black"
    return "frame"


def motion_blur(image: np.ndarray, length_px: float, angle_deg: float) -> np.ndarray:
    """`image` (H, W, C) uint8 smeared along a `length_px` streak at `angle_deg`: the mean
    over a uniform motion during the exposure (a line kernel, sub-pixel exact ends)."""
    if length_px <= 1.0:
        return image
    half = int(math.ceil(length_px / 2)) + 1
    kernel = np.zeros((2 * half + 1, 2 * half + 1), np.float32)
    direction = np.array([math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))])
    count = int(math.ceil(8 * length_px)) + 1
    for t in np.linspace(-length_px / 2, length_px / 2, count):
        u, v = half + t * direction
        u0, v0 = int(math.floor(u)), int(math.floor(v))
        fu, fv = u - u0, v - v0
        kernel[v0, u0] += (1 - fu) * (1 - fv)
        kernel[v0, u0 + 1] += fu * (1 - fv)
        kernel[v0 + 1, u0] += (1 - fu) * fv
        kernel[v0 + 1, u0 + 1] += fu * fv
    kernel /= kernel.sum()
    return cv2.filter2D(image, -1, kernel, borderType=cv2.BORDER_REPLICATE)


def add_noise(image: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """`image` uint8 plus Gaussian noise of `sigma` grey levels, rounded and clipped."""
    if sigma <= 0:
        return image
    noisy = image.astype(np.float32) + rng.normal(0.0, sigma, image.shape).astype(np.float32)
    return np.clip(np.round(noisy), 0, 255).astype(np.uint8)


def _along(points: np.ndarray, s: np.ndarray) -> np.ndarray:
    """The polyline `points` at arc lengths `s`."""
    arc = arc_length(points)
    return np.column_stack([np.interp(s, arc, points[:, 0]), np.interp(s, arc, points[:, 1])])


def occlusion_band(cable_px: np.ndarray, fraction: float, width_px: float) -> np.ndarray:
    """The (K, 2) polygon, px, of a band `width_px` wide along the cable's middle `fraction` of
    its length, with ends square to the cable (so exactly that length is hidden)."""
    arc = arc_length(cable_px)
    s = np.linspace(0.5 - fraction / 2, 0.5 + fraction / 2, max(int(fraction * arc[-1]), 2))
    centre = _along(cable_px, s * arc[-1])
    tangent = np.gradient(centre, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]]) * (width_px / 2)
    return np.vstack([centre + normal, (centre - normal)[::-1]])


def occlude(image: np.ndarray, cable_px: np.ndarray, fraction: float, width_px: float):
    """`image` (H, W, C) uint8 with the middle `fraction` of the cable (polyline `cable_px`)
    covered by a band of the table's colour (the frame's median colour)."""
    if fraction <= 0:
        return image
    table = np.median(image.reshape(-1, image.shape[2]), axis=0)
    out = image.copy()
    band = np.round(occlusion_band(cable_px, fraction, width_px) * 16).astype(np.int32)
    cv2.fillPoly(out, [band], table.tolist(), cv2.LINE_AA, shift=4)
    return out


def second_marker_centre(
    cable_px: np.ndarray, image_size: tuple[int, int], radius_px: float, seed: int
) -> np.ndarray | None:
    """Where to put a distractor disc of `radius_px`: a point at least 4 radii plus 10 px from
    the cable (and so from the marker at its start) and 2 radii inside the image (w, h), the
    nearest such to a point drawn from `seed` (stable while the cable moves). None: no room."""
    width, height = image_size
    margin = 2 * radius_px + 2
    us, vs = np.meshgrid(
        np.arange(margin, width - margin, 4.0), np.arange(margin, height - margin, 4.0)
    )
    spots = np.column_stack([us.ravel(), vs.ravel()])
    length = arc_length(cable_px)[-1]
    dense = _along(cable_px, np.append(np.arange(0.0, length, 2.0), length))
    clearance, _ = cKDTree(dense).query(spots)
    spots = spots[clearance >= 4 * radius_px + 10]
    if len(spots) == 0:
        return None
    anchor = _rng(seed, _PLACEMENT).random(2) * (width, height)
    return spots[np.argmin(np.linalg.norm(spots - anchor, axis=1))]


def apply_frame_faults(
    rgba: np.ndarray,
    faults: FrameFaults,
    time: float,
    frame_period: float,
    cable_px: np.ndarray | None = None,
    marker_radius_px: float = 0.0,
    cable_width_px: float = 0.0,
) -> np.ndarray:
    """The frame at `time` s as the faulty camera delivers it.

    Args:
        rgba: (H, W, 4) uint8 RGBA frame (a Drake ImageRgba8U's data).
        faults: what to inject.
        time: the frame's time, s; frame_period: s between frames (see the module docstring).
        cable_px: (N, 2) the cable's true points in px (u, v), from its marked end; needed for
            occlusion and the second marker.
        marker_radius_px: the marker's radius, px (the second marker's size).
        cable_width_px: the cable's width, px (the occluding band is this plus 8 px wide).

    Returns:
        A new (H, W, 4) uint8 array; (0, 0, 4) for a dropped or missing frame.
    """
    outcome = frame_outcome(faults, time, frame_period)
    if outcome in ("missing", "dropped"):
        return np.zeros((0, 0, 4), np.uint8)
    if outcome == "black":
        black = np.zeros_like(rgba)
        black[..., 3] = 255
        return black
    if time < faults.start_s:
        return rgba.copy()
    needs_cable = faults.occlusion > 0 or faults.second_marker > 0
    if needs_cable and (cable_px is None or len(cable_px) < 2):
        raise ValueError("occlusion and second_marker need the cable's points (cable_px)")
    rgb = np.ascontiguousarray(rgba[..., :3])
    if faults.occlusion > 0:
        rgb = occlude(rgb, np.asarray(cable_px, float), faults.occlusion, cable_width_px + 8.0)
    if faults.second_marker > 0:
        radius = faults.second_marker * marker_radius_px
        size = (rgb.shape[1], rgb.shape[0])
        centre = second_marker_centre(np.asarray(cable_px, float), size, radius, faults.seed)
        if centre is not None:
            rgb = rgb.copy()
            cv2.circle(
                rgb,
                tuple(int(c) for c in np.round(centre * 16)),
                int(round(radius * 16)),
                DISTRACTOR_RGB,
                -1,
                cv2.LINE_AA,
                shift=4,
            )
    rgb = motion_blur(rgb, faults.blur_px, faults.blur_deg)
    rgb = add_noise(
        rgb, faults.noise_sigma, _rng(faults.seed, frame_index(time, frame_period), _NOISE)
    )
    out = np.empty_like(rgba)
    out[..., :3] = rgb
    out[..., 3] = rgba[..., 3]
    return out


class FrameFaultInjector(LeafSystem):
    """Injects `FrameFaults` into a camera's frames.

    .. pydrake_system::

        name: FrameFaultInjector
        input_ports:
        - color_image
        - dlo_points
        output_ports:
        - color_image

    ``color_image`` in and out are ImageRgba8U; a dropped or missing frame is a 0 x 0 image.
    ``dlo_points`` (2N, m, table frame) are the DLO's true points, read only for occlusion and
    the second marker (leave it unconnected otherwise).

    Args:
        faults: what to inject (checked with `frame_faults_problem`; ValueError if bad).
        calibration: table metres <-> pixels of the camera.
        num_points: N.
        frame_period: s between frames (the time of frame k is k * frame_period).
        marker_radius: the marker's radius, m.
        cable_diameter: the DLO's diameter, m.
    """

    def __init__(
        self,
        faults: FrameFaults,
        calibration: PlaneCalibration,
        num_points: int,
        frame_period: float,
        marker_radius: float,
        cable_diameter: float,
    ):
        super().__init__()
        problem = frame_faults_problem(faults, "faults")
        if problem:
            raise ValueError(problem)
        if not (math.isfinite(frame_period) and frame_period > 0):
            raise ValueError(f"frame_period: expected a finite number > 0, got {frame_period!r}")
        self._faults = faults
        self._calibration = calibration
        self._frame_period = frame_period
        self._marker_radius = marker_radius
        self._cable_diameter = cable_diameter
        self._image = self.DeclareAbstractInputPort(
            "color_image", AbstractValue.Make(ImageRgba8U())
        )
        self._points = self.DeclareVectorInputPort("dlo_points", 2 * num_points)
        self.DeclareAbstractOutputPort(
            "color_image",
            lambda: AbstractValue.Make(ImageRgba8U()),
            self._calc,
            prerequisites_of_calc={
                self._image.ticket(),
                self._points.ticket(),
                self.time_ticket(),
            },
        )

    def _calc(self, context, output):
        time = context.get_time()
        faults = self._faults
        cable_px = None
        scale = 0.0
        needs_cable = faults.occlusion > 0 or faults.second_marker > 0
        if needs_cable and frame_outcome(faults, time, self._frame_period) == "frame":
            points = self._points.Eval(context).reshape(-1, 2)
            cable_px = self._calibration.to_pixels(points)
            scale = 1.0 / self._calibration.metres_per_pixel_at(cable_px[len(cable_px) // 2])
        faulted = apply_frame_faults(
            self._image.Eval(context).data,
            faults,
            time,
            self._frame_period,
            cable_px,
            self._marker_radius * scale,
            self._cable_diameter * scale,
        )
        image = output.get_mutable_value()
        image.resize(faulted.shape[1], faulted.shape[0])
        if faulted.size:
            image.mutable_data[:] = faulted
