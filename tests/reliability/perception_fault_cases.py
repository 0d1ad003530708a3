"""Perception faults, frame by frame: the VFP on faulted rendered frames of known shapes.

Each case faults the top camera's rendered frames of four DLO1 shapes (U, I, S, L, as the
camera loop sees them) and runs what the camera shape source runs (`vfp.detect`, then
`points_from_centreline` with the arguments of `dlo_drake.diagram`); the points are compared
with the true ones in mm. A case expects either accurate points (within `max_error_mm` on
every frame) or a typed error on every frame (or, for dropped frames, one of the two per
frame, in the expected proportion). `perception_fault_rows` gives the table rows.
"""

import dataclasses
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from dlo_drake.dlo import DLO1
from dlo_drake.perception import vfp
from dlo_drake.perception.camera import add_top_camera, centreline_height
from dlo_drake.perception.frame_faults import FrameFaults, apply_frame_faults, frame_outcome
from dlo_drake.perception.vfp_system import far_end_extension, points_from_centreline
from dlo_drake.plants.mass_spring import gripper_poses_from_points
from dlo_drake.scenario import Camera
from dlo_drake.shapes import ShapeError, family_shape

CAMERA = Camera()  # shape_source: !Camera {}
SHAPES = (("U", (0.1, 0.0)), ("I", (0.0, 0.0)), ("S", (0.1, -0.25)), ("L", (0.1, 0.1)))
FRAME_PERIOD = 1.0  # s, the controller's period: one frame per control tick.
CALIBRATION = CAMERA.calibration(centreline_height(DLO1))
SPACING_PX = CALIBRATION.spacing_px(DLO1.segment_length, CAMERA.center)
PX_PER_M = 1.0 / CALIBRATION.metres_per_pixel_at(CALIBRATION.to_pixels(np.array(CAMERA.center)))


def _no_marker(rgba: np.ndarray) -> np.ndarray:
    """The frame with its red marker painted over in the table's colour."""
    out = rgba.copy()
    red = (rgba[..., 0].astype(int) - rgba[..., 1:3].max(axis=2)) > 60
    out[red, :3] = np.median(rgba[..., :3].reshape(-1, 3), axis=0)
    return out


@dataclasses.dataclass(frozen=True)
class PerceptionCase:
    """A frame fault and what the VFP must do with it.

    Exactly one of `faults` (injected as the camera loop would, at frame times
    `times_s`) and `transform` (the frame replaced by `transform(rgba)`) is set.
    `errors` empty: every frame must give points within `max_error_mm` of the truth;
    otherwise every frame must raise one of `errors` (class names), or with `mixed` exactly the
    frames the faults drop or hide raise one and the others are accurate, or with `either`
    each frame raises one or is accurate (the fault may or may not destroy a frame).
    `known_limit`: the VFP is known not to meet the expectation yet (reported, not hidden).
    """

    name: str
    fault: str
    faults: FrameFaults | None = None
    transform: Callable[[np.ndarray], np.ndarray] | None = None
    errors: tuple[str, ...] = ()
    max_error_mm: float = 4.0
    times_s: tuple[float, ...] = (0.0,)
    mixed: bool = False
    either: bool = False
    known_limit: bool = False

    @property
    def expected(self) -> str:
        accurate = f"points within {self.max_error_mm:g} mm"
        if not self.errors:
            return accurate
        raised = " or ".join(self.errors)
        if self.either:
            return f"each frame: {raised}, or {accurate}"
        return f"{raised} per faulted frame, else {accurate}" if self.mixed else raised


_BLUR_ANGLES = (0.0, 45.0, 90.0, 135.0)
CASES = [
    PerceptionCase("clean frame", "none", FrameFaults(), max_error_mm=3.0),
    PerceptionCase(
        "empty frame", "a 0 x 0 image (no frame arrived)", FrameFaults(drop_fraction=1.0),
        errors=("NoFrameError",),
    ),
    PerceptionCase(
        "float frame", "float32 RGBA in 0..1", transform=lambda f: f.astype(np.float32) / 255,
        errors=("FrameFormatError",),
    ),
    PerceptionCase(
        "uint16 frame", "uint16 RGBA", transform=lambda f: f.astype(np.uint16) * 257,
        errors=("FrameFormatError",),
    ),
    PerceptionCase(
        "one-channel frame", "(H, W, 1) grey", transform=lambda f: f[..., :1].copy(),
        errors=("FrameFormatError",),
    ),
    PerceptionCase(
        "all-black frame", "every frame black", FrameFaults(black_fraction=1.0),
        errors=("BlankFrameError",),
    ),
    PerceptionCase(
        "all-white frame", "every pixel 255", transform=lambda f: np.full_like(f, 255),
        errors=("BlankFrameError",),
    ),
    PerceptionCase(
        "no marker", "the red marker painted over", transform=_no_marker,
        errors=("NoMarkerError",),
    ),
    PerceptionCase(
        "two markers", "a second red disc as large as the marker, off the cable",
        FrameFaults(second_marker=1.0), errors=("AmbiguousMarkerError",),
    ),
    PerceptionCase(
        "red speck", "a red disc of 0.4 x the marker's radius, off the cable",
        FrameFaults(second_marker=0.4), max_error_mm=3.0,
    ),
    PerceptionCase(
        "large red blob", "a red disc of 2 x the marker's radius, off the cable",
        FrameFaults(second_marker=2.0), errors=("NoDloError", "AmbiguousMarkerError"),
    ),
    PerceptionCase(
        "occlusion 5 %", "the middle 5 % of the cable hidden (table colour)",
        FrameFaults(occlusion=0.05), max_error_mm=3.0,
    ),
    *[
        PerceptionCase(
            f"occlusion {percent} %", f"the middle {percent} % of the cable hidden (table colour)",
            FrameFaults(occlusion=percent / 100), errors=("ShapeError", "TooFewPointsError"),
        )
        for percent in (10, 20, 30)
    ],
    *[
        PerceptionCase(
            f"noise sigma {sigma}", f"Gaussian noise, sigma {sigma} grey levels, 3 frames",
            FrameFaults(noise_sigma=sigma), times_s=(0.0, 1.0, 2.0), max_error_mm=3.5,
        )
        for sigma in (5, 10, 20)
    ],
    *[
        PerceptionCase(
            f"motion blur {f'{b / DLO1.diameter / PX_PER_M:.1f}'} d", f"a {b} px streak "
            f"(cable {DLO1.diameter * PX_PER_M:.1f} px wide) at 0, 45, 90, 135 deg",
            transform=None, faults=FrameFaults(blur_px=b),
            # A streak smears the cable's ends by its length: where they are is uncertain by
            # half of it.
            max_error_mm=max(5.0, round(0.5e3 * b / PX_PER_M + 1.0, 1)),
            errors=() if b < 4 else ("ShapeError", "TooFewPointsError", "NoDloError"),
            either=b >= 4,
        )
        for b in (3, 6)
    ],
    PerceptionCase(
        "dropped frames 10 %", "10 % of 30 frames dropped (empty images)",
        FrameFaults(drop_fraction=0.1, seed=3), errors=("NoFrameError",), mixed=True,
        times_s=tuple(float(k) for k in range(30)), max_error_mm=3.0,
    ),
    PerceptionCase(
        "1 s gap", "no frames for 1 s from t = 2 s (frames every 0.25 s)",
        FrameFaults(gaps=[[2.0, 1.0]]), errors=("NoFrameError",), mixed=True,
        times_s=tuple(0.25 * k for k in range(20)), max_error_mm=3.0,
    ),
]  # fmt: skip


def render_shapes() -> list[tuple[np.ndarray, np.ndarray]]:
    """(true points (N, 2) m, rendered RGBA frame) for each of SHAPES."""
    frames = []
    for family, position in SHAPES:
        points = family_shape(family, DLO1.length, DLO1.num_points, translation=position)
        builder = DiagramBuilder()
        shape = builder.AddSystem(ConstantVectorSource(points.reshape(-1)))
        poses = builder.AddSystem(ConstantVectorSource(gripper_poses_from_points(points)))
        sensor = add_top_camera(
            builder, CAMERA, DLO1, shape.get_output_port(), poses.get_output_port()
        )
        context = builder.Build().CreateDefaultContext()
        port = sensor.GetOutputPort("color_image")
        frames.append((points, port.Eval(sensor.GetMyContextFromRoot(context)).data.copy()))
    return frames


def measure(rgba: np.ndarray, truth: np.ndarray) -> tuple[float | None, str | None]:
    """(max point error in mm, None) or (None, the error's class name) for one frame, with
    what the camera shape source runs."""
    bgr = rgba[..., 2::-1] if rgba.ndim == 3 and rgba.shape[-1] >= 3 else rgba
    try:
        result = vfp.detect(np.ascontiguousarray(bgr), 2, SPACING_PX)
        points = points_from_centreline(
            CALIBRATION.to_metres(result.path_px),
            DLO1.segment_length,
            DLO1.num_points,
            start_offset=0.5 * DLO1.diameter,
            end_extension=far_end_extension(0.5 * DLO1.diameter, DLO1.segment_length),
        )
    except (vfp.VfpError, ShapeError) as error:
        return None, type(error).__name__
    return float(np.linalg.norm(points - truth, axis=1).max() * 1000), None


def faulted_frames(case: PerceptionCase, truth: np.ndarray, rgba: np.ndarray):
    """The case's frames of one shape."""
    if case.transform is not None:
        return [case.transform(rgba)]
    cable_px = CALIBRATION.to_pixels(truth)
    faults = [case.faults]
    if case.faults.blur_px > 0:
        faults = [dataclasses.replace(case.faults, blur_deg=a) for a in _BLUR_ANGLES]
    return [
        apply_frame_faults(
            rgba,
            f,
            t,
            FRAME_PERIOD,
            cable_px,
            CAMERA.marker_radius * PX_PER_M,
            DLO1.diameter * PX_PER_M,
        )
        for f in faults
        for t in case.times_s
    ]


def run_case(case: PerceptionCase, shapes, tmp_dir: Path | None = None) -> dict:
    """The case's table row: case, fault, expected, observed, figures, passed."""
    errors_mm, raised, wrong = [], {}, []
    for index, (truth, rgba) in enumerate(shapes):
        frames = faulted_frames(case, truth, rgba)
        if tmp_dir is not None and index == 0 and frames[0].size and frames[0].dtype == np.uint8:
            name = "".join(c if c.isalnum() else "_" for c in case.name)
            cv2.imwrite(str(Path(tmp_dir) / f"{name}.png"), frames[0][..., 2::-1])
        for frame in frames:
            error_mm, error = measure(frame, truth)
            if error is not None:
                raised[error] = raised.get(error, 0) + 1
                if error not in case.errors:
                    wrong.append(error)
            else:
                errors_mm.append(error_mm)
    count = sum(raised.values()) + len(errors_mm)
    worst = max(errors_mm) if errors_mm else None
    accurate = worst is None or worst <= case.max_error_mm
    if not case.errors:
        passed = not raised and accurate
    elif case.either:
        passed = not wrong and accurate
    elif case.mixed:
        faulted = sum(frame_outcome(case.faults, t, FRAME_PERIOD) != "frame" for t in case.times_s)
        passed = not wrong and accurate and sum(raised.values()) == faulted * len(shapes) > 0
    else:
        passed = not errors_mm and not wrong
    parts = [f"{name} on {n} of {count} frames" for name, n in sorted(raised.items())]
    if errors_mm:
        parts.append(
            f"points on {len(errors_mm)} of {count} frames, max error {worst:.1f} mm "
            f"(mean of per-frame maxima {np.mean(errors_mm):.1f} mm)"
        )
    figures = "" if worst is None else f"max {worst:.2f} mm"
    if raised:
        figures = ", ".join(filter(None, [figures, f"{sum(raised.values())}/{count} raised"]))
    return {
        "case": case.name,
        "fault": case.fault,
        "expected": case.expected,
        "observed": "; ".join(parts),
        "figures": figures,
        "passed": passed,
        "known_limit": case.known_limit,
    }


def perception_fault_rows(tmp_dir) -> list[dict]:
    """Every case's row (keys case, fault, expected, observed, figures, passed, known_limit);
    the first shape's faulted frame of each case is written to `tmp_dir` as PNG."""
    shapes = render_shapes()
    return [run_case(case, shapes, Path(tmp_dir)) for case in CASES]
