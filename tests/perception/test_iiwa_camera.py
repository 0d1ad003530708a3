"""The camera of the iiwa station: a tilted TopCamera rendering the station's whole scene, and
the VFP on its frames against the station's true DLO points.

Run as a script to print the measured figures and write frames and VFP debug images to
/tmp/iiwa_camera/: `.venv/bin/python tests/perception/test_iiwa_camera.py`.
"""

import dataclasses
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from pydrake.geometry import Role

from dlo_drake.dlo import DLO1
from dlo_drake.perception.camera import TopCamera, even_lighting
from dlo_drake.perception.vfp import debug_image, detect
from dlo_drake.perception.vfp_system import far_end_extension, points_from_centreline
from dlo_drake.plants.iiwa_station import (
    CLAMP_HIDDEN_LENGTH,
    FRONT_CAMERA,
    IiwaStation,
    StationError,
)
from dlo_drake.scenario import IiwaSim
from dlo_drake.shapes import family_shape

# Desired and initial shapes of diagrams/iiwa_sim.yaml (U1..U5, S1..S5, U1's initial I, OC1's
# initial mirrored U), and the VFP's measured error on each (mean, max) with margin, m.
SHAPES = {
    "U": (family_shape("U", DLO1.length, DLO1.num_points, translation=(0.1, 0.0)), 0.005, 0.007),
    "S": (family_shape("S", DLO1.length, DLO1.num_points, translation=(0.1, 0.0)), 0.006, 0.008),
    "I": (family_shape("I", DLO1.length, DLO1.num_points), 0.003, 0.004),
    # Gripper 1's heading points away from the camera: its tool hides more of the cable.
    "mirrored U": (family_shape("U", DLO1.length, DLO1.num_points, mirror=True), 0.015, 0.032),
}


def vfp_points(frame_bgr, station: IiwaStation, params=DLO1):
    """What VfpShapeSource makes of a frame, with the clamp point c_1 CLAMP_HIDDEN_LENGTH behind
    the cable's visible start (inside the jaw). Returns (points (N, 2) m, the VFP result)."""
    calibration = station.camera_calibration()
    result = detect(frame_bgr, 2, station.camera_spacing_px())
    points = points_from_centreline(
        calibration.to_metres(result.path_px),
        params.segment_length,
        params.num_points,
        start_offset=-CLAMP_HIDDEN_LENGTH,
        end_extension=far_end_extension(-CLAMP_HIDDEN_LENGTH, params.segment_length),
    )
    return points, result


def render(station: IiwaStation):
    """The station's frame at its initial state (BGR) and its true DLO points (N, 2) in m."""
    context = station.diagram.CreateDefaultContext()
    station.set_initial_state(context)
    rgba = station.diagram.GetOutputPort("color_image").Eval(context).data
    truth = station.diagram.GetOutputPort("dlo_points").Eval(context).reshape(-1, 2)
    return np.ascontiguousarray(rgba[:, :, 2::-1]), truth


@pytest.fixture(scope="module", params=list(SHAPES))
def rendered(request):
    """(name, station, frame, true points) for each shape."""
    station = IiwaStation(IiwaSim(), DLO1, SHAPES[request.param][0], camera=FRONT_CAMERA)
    return (request.param, station, *render(station))


def test_tilted_camera_looks_at_its_centre():
    """A tilted camera stands height * tan(tilt) back from `center`, towards the image bottom,
    at `height`, its optical axis through `center` and its image x axis horizontal at `yaw`."""
    camera = TopCamera(center=[0.3, 0.1], height=0.9, yaw_deg=30.0, tilt_deg=40.0, pixel_samples=1)
    X_WC = camera.pose()
    R = X_WC.rotation().matrix()
    back = 0.9 * np.tan(np.deg2rad(40.0))
    up = np.array([-np.sin(np.deg2rad(30.0)), np.cos(np.deg2rad(30.0))])
    np.testing.assert_allclose(X_WC.translation(), [*(np.array([0.3, 0.1]) - back * up), 0.9])
    hit = X_WC.translation() + camera.distance() * R[:, 2]
    np.testing.assert_allclose(hit, [0.3, 0.1, 0.0], atol=1e-12)
    np.testing.assert_allclose(R[:, 0], [np.cos(np.deg2rad(30)), np.sin(np.deg2rad(30)), 0.0])
    # The centre pixel sees `center` (at 319, 239 in the rendered frames' OpenCV pixel
    # coordinates: see TopCamera.calibration); the image bottom is nearer the camera than its
    # top.
    calibration = camera.calibration(0.0)
    np.testing.assert_allclose(calibration.to_pixels([0.3, 0.1]), [319.0, 239.0], atol=1e-9)
    near, far = calibration.to_metres([[319.5, 479.0], [319.5, 0.0]])
    foot = X_WC.translation()[:2]
    assert np.linalg.norm(near - foot) < np.linalg.norm(far - foot)


def test_untilted_camera_keeps_the_straight_down_pose():
    """tilt 0 is the straight-down camera: z down at `height` above `center`."""
    X_WC = TopCamera(center=[0.35, 0.02], height=1.3, yaw_deg=90.0).pose()
    np.testing.assert_allclose(X_WC.translation(), [0.35, 0.02, 1.3])
    np.testing.assert_allclose(X_WC.rotation().matrix()[:, 2], [0, 0, -1], atol=1e-15)


def test_bad_tilt_is_refused():
    """A camera tilted to the horizon or beyond is a ValueError naming tilt."""
    with pytest.raises(ValueError, match="tilt"):
        TopCamera(center=[0.0, 0.0], height=1.0, yaw_deg=0.0, tilt_deg=90.0)


def test_even_lighting_lights_every_orientation_alike():
    """The twelve lights give every surface normal 85 % to 100 % of the same light, and one
    facing up about as much as a single light of intensity 1 facing it."""
    lights = even_lighting()
    directions = np.array([light.direction for light in lights])
    intensities = np.array([light.intensity for light in lights])
    assert len(lights) == 12 and all(light.frame == "world" for light in lights)
    np.testing.assert_allclose(np.linalg.norm(directions, axis=1), 1.0)
    normals = np.random.default_rng(0).normal(size=(20000, 3))
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    received = np.maximum(0.0, -normals @ directions.T) @ intensities
    assert received.min() > 0.85 * received.max()
    up = np.maximum(0.0, -np.array([0.0, 0.0, 1.0]) @ directions.T) @ intensities
    assert 0.9 < up < 1.1


def test_hidden_length_is_half_the_jaw(rendered):
    """CLAMP_HIDDEN_LENGTH is half each jaw's length along the heading, and the jaw is centred
    on the clamp point (models/tools)."""
    _, station, _, _ = rendered
    inspector = station.diagram.GetSubsystemByName("scene_graph").model_inspector()
    jaws = [
        geometry
        for geometry in inspector.GetAllGeometryIds(Role.kPerception)
        if inspector.GetName(geometry).endswith("::jaw_visual")
    ]
    assert len(jaws) == 2
    for jaw in jaws:
        assert inspector.GetShape(jaw).width() == pytest.approx(2 * CLAMP_HIDDEN_LENGTH)
        np.testing.assert_allclose(inspector.GetPoseInFrame(jaw).translation()[:2], 0.0)


def test_frame_shows_the_red_jaw_at_gripper_1(rendered):
    """The 640x480 frame has the red marker (the start tool's jaw) around c_1's pixel and none
    around c_N's."""
    _, station, frame, truth = rendered
    assert frame.shape == (480, 640, 3)
    hsv = cv2.cvtColor(frame, cv2.COLOR_BGR2HSV)
    red = ((hsv[..., 0] <= 10) | (hsv[..., 0] >= 170)) & (hsv[..., 1] > 100) & (hsv[..., 2] > 80)
    first, last = np.round(station.camera_calibration().to_pixels(truth[[0, -1]])).astype(int)
    assert red[first[1] - 12 : first[1] + 13, first[0] - 12 : first[0] + 13].sum() > 40
    assert red[last[1] - 12 : last[1] + 13, last[0] - 12 : last[0] + 13].sum() == 0


def test_vfp_finds_the_true_points(rendered):
    """The VFP on the rendered station frame finds the true DLO points within the shape's
    measured tolerances (SHAPES), in metres on the DLO plane."""
    name, station, frame, truth = rendered
    points, _ = vfp_points(frame, station)
    errors = np.linalg.norm(points - truth, axis=1)
    _, mean_tolerance, max_tolerance = SHAPES[name]
    assert errors.mean() < mean_tolerance and errors.max() < max_tolerance, errors


def test_calibration_is_on_the_dlo_plane(rendered):
    """The calibration maps the true points' pixels back to them on the plane z = clamp_height
    (and not on the table, 0.05 m below)."""
    _, station, _, truth = rendered
    calibration = station.camera_calibration()
    np.testing.assert_allclose(
        calibration.to_metres(calibration.to_pixels(truth)), truth, atol=1e-9
    )
    on_table = dataclasses.replace(station.camera, height=station.camera.height - 0.05)
    assert not np.allclose(on_table.calibration(0.0).homography, calibration.homography)
    assert station.camera_spacing_px() == pytest.approx(
        calibration.spacing_px(DLO1.segment_length, FRONT_CAMERA.center)
    )


def test_station_without_a_camera_has_no_calibration():
    """camera_calibration of a station built without a camera is a StationError."""
    station = IiwaStation(IiwaSim(), DLO1, SHAPES["I"][0])
    assert not station.diagram.HasOutputPort("color_image")
    with pytest.raises(StationError, match="no camera"):
        station.camera_calibration()


def measure(out=Path("/tmp/iiwa_camera")) -> None:
    """Print the VFP's errors (px and mm) and costs per shape; write frames and debug images."""
    out.mkdir(parents=True, exist_ok=True)
    print("| shape | mean mm | max mm | mean px | max px | render ms | VFP ms |")
    print("|---|---|---|---|---|---|---|")
    for name, (shape, _, _) in SHAPES.items():
        station = IiwaStation(IiwaSim(), DLO1, shape, camera=FRONT_CAMERA)
        context = station.diagram.CreateDefaultContext()
        station.set_initial_state(context)
        port = station.diagram.GetOutputPort("color_image")
        port.Eval(context)  # The renderer's first frame sets it up.
        renders, vfps = [], []
        for _ in range(5):
            context.get_mutable_state()  # Marks the state changed: the frame is rendered anew.
            start = time.perf_counter()
            rgba = port.Eval(context).data
            renders.append(time.perf_counter() - start)
            frame = np.ascontiguousarray(rgba[:, :, 2::-1])
            start = time.perf_counter()
            points, result = vfp_points(frame, station)
            vfps.append(time.perf_counter() - start)
        truth = station.diagram.GetOutputPort("dlo_points").Eval(context).reshape(-1, 2)
        metres = np.linalg.norm(points - truth, axis=1)
        calibration = station.camera_calibration()
        pixels = calibration.to_pixels(points) - calibration.to_pixels(truth)
        pixels = np.linalg.norm(pixels, axis=1)
        print(
            f"| {name} | {1e3 * metres.mean():.1f} | {1e3 * metres.max():.1f} | "
            f"{pixels.mean():.2f} | {pixels.max():.2f} | {1e3 * np.median(renders):.0f} | "
            f"{1e3 * np.median(vfps):.0f} |"
        )
        stem = name.replace(" ", "_")
        cv2.imwrite(str(out / f"{stem}_frame.png"), frame)
        debug = debug_image(frame, result, f"{name}: mean {1e3 * metres.mean():.1f} mm")
        for point in np.round(calibration.to_pixels(truth)).astype(int):
            cv2.drawMarker(debug, tuple(int(v) for v in point), (255, 0, 0), cv2.MARKER_DIAMOND, 7)
        cv2.imwrite(str(out / f"{stem}_vfp_debug.png"), debug)


if __name__ == "__main__":
    measure(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("/tmp/iiwa_camera"))
