import dataclasses
from pathlib import Path

import cv2
import numpy as np
import pytest
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from mcap.reader import make_reader
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource
from pydrake.systems.sensors import ImageRgba8U

from dlo_drake.dlo import DLO1
from dlo_drake.io.mcap_log import last_camera_frame, schema_names
from dlo_drake.io.report import write_camera_overlay
from dlo_drake.perception import vfp
from dlo_drake.perception.camera import TopCamera, add_top_camera, centreline_height
from dlo_drake.perception.vfp_system import (
    ShapeSourceError,
    VfpShapeSource,
    points_from_centreline,
)
from dlo_drake.plants.mass_spring import gripper_poses_from_points
from dlo_drake.scenario import Camera, ScenarioError, load_scenario
from dlo_drake.shapes import FAMILIES, family_shape, mirror_across_chord
from dlo_drake.simulation import run

CAMERA_LOOP = Path(__file__).parents[2] / "diagrams" / "camera_loop.yaml"
CAMERA = Camera()  # shape_source: !Camera {}


def test_points_from_a_straight_centreline():
    """On a straight centreline the points start `start_offset` along it, l_s apart, and the
    far end's extension lets the last point land on it."""
    path = np.column_stack([np.linspace(-0.004, 0.699, 500), np.zeros(500)])
    points = points_from_centreline(path, 0.7 / 9, 10, 0.004, 0.02)
    np.testing.assert_allclose(points[:, 0], np.arange(10) * 0.7 / 9, atol=1e-12)


@pytest.mark.parametrize(
    "family, position",
    [
        ("U", (0.1, 0.0)),
        ("I", (0.0, 0.0)),
        ("S", (0.1, -0.25)),
        ("L", (0.1, 0.1)),
        ("M", (0.1, 0.0)),
    ],
)
def test_vfp_on_rendered_frames(family, position):
    """The VFP on the rendered top view (2.1 mm pixels) finds the true points to 1 mm mean,
    1.5 mm max (measured: 0.07-0.75 mm mean, 0.91 mm max)."""
    points = family_shape(family, DLO1.length, DLO1.num_points, translation=position)
    builder = DiagramBuilder()
    shape = builder.AddSystem(ConstantVectorSource(points.reshape(-1)))
    poses = builder.AddSystem(ConstantVectorSource(gripper_poses_from_points(points)))
    sensor = add_top_camera(builder, CAMERA, DLO1, shape.get_output_port(), poses.get_output_port())
    calibration = CAMERA.calibration(centreline_height(DLO1))
    vfp = builder.AddSystem(
        VfpShapeSource(
            calibration,
            DLO1.num_points,
            DLO1.segment_length,
            calibration.spacing_px(DLO1.segment_length, CAMERA.center),
            0.5 * DLO1.diameter,
            period=1.0,
        )
    )
    builder.Connect(sensor.GetOutputPort("color_image"), vfp.GetInputPort("color_image"))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    estimate = (
        vfp.GetOutputPort("dlo_points").Eval(vfp.GetMyContextFromRoot(context)).reshape(-1, 2)
    )
    errors = np.linalg.norm(estimate - points, axis=1)
    assert errors.mean() < 0.001 and errors.max() < 0.0015, errors


@pytest.mark.parametrize("family", FAMILIES)
def test_the_far_end_lies_on_the_rendered_cable(family):
    """The VFP's centreline ends within 0.3 px of the cable's end line (the skeleton's last
    pixels turn up to 0.6 px off it on these frames; measured after the fix: 0.15 px at most)."""
    points = mirror_across_chord(
        family_shape(family, DLO1.length, DLO1.num_points, translation=(0.15, -0.3), rotation=0.7)
    )
    image = rendered_frame(points).data
    result = vfp.detect(np.ascontiguousarray(image[:, :, 2::-1]), 2)
    pixels = CAMERA.calibration(centreline_height(DLO1)).to_pixels(points)
    direction = (pixels[-1] - pixels[-2]) / np.linalg.norm(pixels[-1] - pixels[-2])
    assert abs((result.path_px[-1] - pixels[-1]) @ [-direction[1], direction[0]]) < 0.3


def rendered_frame(points: np.ndarray, camera: TopCamera = CAMERA) -> ImageRgba8U:
    """The top camera's frame of the DLO lying in `points`."""
    builder = DiagramBuilder()
    shape = builder.AddSystem(ConstantVectorSource(points.reshape(-1)))
    poses = builder.AddSystem(ConstantVectorSource(gripper_poses_from_points(points)))
    sensor = add_top_camera(builder, camera, DLO1, shape.get_output_port(), poses.get_output_port())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    return sensor.GetOutputPort("color_image").Eval(sensor.GetMyContextFromRoot(context))


def vfp_source() -> VfpShapeSource:
    calibration = CAMERA.calibration(centreline_height(DLO1))
    spacing = calibration.spacing_px(DLO1.segment_length, CAMERA.center)
    return VfpShapeSource(
        calibration, DLO1.num_points, DLO1.segment_length, spacing, 0.0035, period=1.0
    )


def test_a_failed_frame_keeps_the_last_good_shape_and_is_not_valid():
    """A good frame is valid and recorded at the tick; then an empty frame (none arrived) and a
    blank one keep those points with shape_valid 0, and each failed tick is counted with its
    reason; a good frame is valid again."""
    points = family_shape("U", DLO1.length, DLO1.num_points, translation=(0.1, 0.0))
    good = rendered_frame(points)
    blank = ImageRgba8U(640, 480)
    blank.mutable_data[:] = 200
    source = vfp_source()
    simulator = Simulator(source)
    context = simulator.get_mutable_context()
    image, shape, valid = (
        source.GetInputPort("color_image"),
        source.GetOutputPort("dlo_points"),
        source.GetOutputPort("shape_valid"),
    )
    image.FixValue(context, good)
    simulator.AdvanceTo(0.5)  # the tick at 0 records the good shape
    measured = shape.Eval(context).copy()
    assert valid.Eval(context)[0] == 1.0 and np.abs(measured - points.reshape(-1)).max() < 0.005
    for tick, frame in ((1, ImageRgba8U(0, 0)), (2, blank)):
        image.FixValue(context, frame)
        assert valid.Eval(context)[0] == 0.0
        np.testing.assert_array_equal(shape.Eval(context), measured)
        simulator.AdvanceTo(tick + 0.5)
        assert source.failed_frames(context) == tick
    assert source.last_error(context).split(":")[0].endswith("Error")  # the VFP's typed error
    image.FixValue(context, good)
    assert valid.Eval(context)[0] == 1.0


def test_shape_time_is_the_frame_capture_and_a_failed_frame_keeps_the_good_one():
    """Unconnected frame_time: the shape is of now. Connected: shape_time is the frame's
    capture time, and after a failed frame (none arrived) that of the last good shape."""
    good = rendered_frame(family_shape("U", DLO1.length, DLO1.num_points, translation=(0.1, 0)))
    source = vfp_source()
    simulator = Simulator(source)
    context = simulator.get_mutable_context()
    image, frame_time = source.GetInputPort("color_image"), source.GetInputPort("frame_time")
    shape_time = source.GetOutputPort("shape_time")
    image.FixValue(context, good)
    context.SetTime(2.0)
    assert shape_time.Eval(context)[0] == 2.0
    frame_time.FixValue(context, [1.7])
    assert shape_time.Eval(context)[0] == 1.7
    simulator.AdvanceTo(2.5)  # the tick at 2.0 records the good shape and its time
    image.FixValue(context, ImageRgba8U(0, 0))
    frame_time.FixValue(context, [2.4])
    assert shape_time.Eval(context)[0] == 1.7


def test_no_shape_from_the_first_frame_is_a_shape_source_error():
    """With no good frame yet there is nothing to hold: ShapeSourceError saying why."""
    source = vfp_source()
    context = source.CreateDefaultContext()
    source.GetInputPort("color_image").FixValue(context, ImageRgba8U(0, 0))
    with pytest.raises(ShapeSourceError, match="no frame arrived"):
        source.GetOutputPort("dlo_points").Eval(context)


def test_u1_converges_through_pixels(tmp_path):
    """U1 with the controller reading the VFP of rendered frames converges on the true shape,
    the summary says how far the estimate was, the log holds one JPEG frame per sample, and
    the run's camera.png (drawn from memory) and `dlo-drake report`'s (from the log) show the
    last frame's annotations."""
    out = tmp_path / "out"
    out.mkdir()
    log = out / "run.mcap"
    summary = run(load_scenario(CAMERA_LOOP, "U1"), name="U1", out_dir=out).summary
    assert summary.converged, summary.e_mean_m
    assert summary.vfp_error_mean_m < 0.004 and summary.vfp_failed_frames == 0
    assert schema_names(log)["/camera/color"] == "foxglove.CompressedImage"
    with log.open("rb") as stream:
        frames = [
            CompressedImage.FromString(message.data)
            for _, _, message in make_reader(stream).iter_messages(topics=["/camera/color"])
        ]
    assert len(frames) == summary.iterations + 1
    image = cv2.imdecode(np.frombuffer(frames[-1].data, np.uint8), cv2.IMREAD_COLOR)
    assert frames[-1].format == "jpeg" and image.shape == (480, 640, 3)
    # The last frame's annotations: the true shape, then the VFP's points as a polyline and
    # as points, at the projections of the summary's shapes.
    assert schema_names(log)["/camera/annotations"] == "foxglove.ImageAnnotations"
    frame = last_camera_frame(log)
    assert [kind for kind, _, _ in frame.annotations] == ["LINE_STRIP", "LINE_STRIP", "POINTS"]
    calibration = CAMERA.calibration(centreline_height(DLO1))
    true_px, estimate_px = (
        calibration.to_pixels(np.array(getattr(summary, key)))
        for key in ("final_points", "vfp_final_points")
    )
    np.testing.assert_allclose(frame.annotations[0][2], true_px, atol=1e-6)
    np.testing.assert_allclose(frame.annotations[2][2], estimate_px, atol=1e-6)
    # The overlay PNGs show it: orange points where the annotations put them.
    assert write_camera_overlay(log, tmp_path / "camera.png")
    u, v = np.round(estimate_px[4]).astype(int)
    for png in (tmp_path / "camera.png", out / "camera.png"):
        overlay = cv2.imread(str(png))
        patch = overlay[v - 4 : v + 5, u - 4 : u + 5].reshape(-1, 3).astype(int)
        assert np.any((patch[:, 2] > 200) & (patch[:, 0] < 80)), patch  # orange: red, no blue


def test_a_rendered_camera_with_the_real_arms_is_refused():
    """Real arms send the shape over LCM: a rendered camera is a scenario error naming
    shape_source."""
    with pytest.raises(ScenarioError, match="shape_source"):
        load_scenario(CAMERA_LOOP, "U1", "{plant: !IiwaLcm {}}")


def test_points_start_behind_the_visible_centreline_when_c1_is_hidden():
    """A negative start offset (c_1 inside the tool) extends the centreline back along its
    first centimetre: the points start that far before its visible start."""
    path = np.column_stack([np.linspace(0.0, 0.75, 500), np.zeros(500)])
    points = points_from_centreline(path, 0.7 / 9, 10, -0.02, 0.0)
    np.testing.assert_allclose(points[:, 0], -0.02 + np.arange(10) * 0.7 / 9, atol=1e-12)
    np.testing.assert_allclose(points[:, 1], 0.0, atol=1e-12)


@pytest.mark.slow
def test_u1_on_the_simulated_arms_converges_through_pixels(tmp_path):
    """The station's front camera renders arms, tools and cable; the VFP's shape closes the loop
    on the simulated iiwa arms: U1 converges with no failed frame and no joint limit exceeded,
    and the logged frames are the station's."""
    scenario = load_scenario(CAMERA_LOOP.parent / "iiwa_camera.yaml", "U1")
    summary = run(scenario, name="U1", log_path=tmp_path / "run.mcap").summary
    assert summary.converged, summary.e_mean_m
    assert summary.vfp_failed_frames == 0 and summary.vfp_error_mean_m < 0.005
    assert summary.joint_limit_violations == 0
    frame = last_camera_frame(tmp_path / "run.mcap")
    assert frame.image_bgr.shape == (480, 640, 3) and len(frame.annotations) == 3


def test_the_far_end_extends_along_its_last_centimetre_not_its_last_pixel():
    """A centreline whose last millimetre hooks sideways (a smeared end) is extended along its
    last centimetre: the last point stays within 3 mm of the cable's line (along the hook's
    own direction it would be 9 mm off)."""
    straight = np.column_stack([np.linspace(0.0, 0.69, 700), np.zeros(700)])
    hooked = np.vstack([straight, [[0.6905, 0.001]]])  # the last step turns ~63 deg
    points = points_from_centreline(hooked, 0.7 / 9, 10, 0.0, 0.02)
    assert abs(points[-1, 1]) < 0.003 and abs(points[-1, 0] - 0.7) < 0.002, points[-1]


@pytest.mark.parametrize("pixel_samples", [1, 3])
@pytest.mark.parametrize("rotation_deg", [0.0, 90.0, 30.0])
def test_the_calibration_projects_onto_the_rendered_cable(rotation_deg, pixel_samples):
    """The dark centroid across a straight rendered cable lies on the calibration's projection
    of its axis to 0.1 px, whichever way the cable runs in the image and however many samples
    per pixel are rendered (the renderer's half-pixel convention is in the calibration)."""
    camera = dataclasses.replace(CAMERA, pixel_samples=pixel_samples)
    position = (0.0, 0.0) if rotation_deg != 90.0 else (0.35, -0.3)
    points = family_shape(
        "I", DLO1.length, DLO1.num_points, translation=position, rotation=np.deg2rad(rotation_deg)
    )
    grey = rendered_frame(points, camera).data[:, :, :3].astype(np.float32).mean(axis=2)
    pixels = camera.calibration(centreline_height(DLO1)).to_pixels(points)
    across = np.arange(-8.0, 8.01, 0.25)
    for k in range(3, 7):  # segment midpoints away from the marker and the far end
        middle = 0.5 * (pixels[k] + pixels[k + 1])
        direction = (pixels[k + 1] - pixels[k]) / np.linalg.norm(pixels[k + 1] - pixels[k])
        normal = np.array([-direction[1], direction[0]])
        samples = (middle + across[:, None] * normal).astype(np.float32)
        profile = cv2.remap(grey, samples[None, :, 0], samples[None, :, 1], cv2.INTER_LINEAR)[0]
        darkness = profile.max() - profile
        assert abs((darkness * across).sum() / darkness.sum()) < 0.1
