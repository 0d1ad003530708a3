import time

import cv2
import numpy as np
from drake import lcmt_scope
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from dlo_drake.dlo import DLO1
from dlo_drake.hardware.shape_publisher import (
    ShapePublisher,
    build_camera_shape_process,
    run_camera_shape_process,
)
from dlo_drake.perception.camera import add_top_camera, centreline_height
from dlo_drake.perception.frame_sources import ImageFolderSource
from dlo_drake.plants.mass_spring import gripper_poses_from_points
from dlo_drake.scenario import Camera
from dlo_drake.shapes import family_shape

CAMERA = Camera()  # shape_source: !Camera {}


def write_frame(points: np.ndarray, path) -> None:
    """The top camera's frame of the DLO lying in `points`, as a PNG."""
    builder = DiagramBuilder()
    shape = builder.AddSystem(ConstantVectorSource(points.reshape(-1)))
    poses = builder.AddSystem(ConstantVectorSource(gripper_poses_from_points(points)))
    sensor = add_top_camera(builder, CAMERA, DLO1, shape.get_output_port(), poses.get_output_port())
    context = builder.Build().CreateDefaultContext()
    rgba = sensor.GetOutputPort("color_image").Eval(sensor.GetMyContextFromRoot(context)).data
    cv2.imwrite(str(path), np.ascontiguousarray(rgba[:, :, 2::-1]))


def test_a_shape_is_stamped_with_its_capture_on_the_system_clock_and_sent_once():
    """A shape captured 0.3 s before the first tick (t = 5.0, shape_time 4.7) goes out
    stamped 0.3 s before the system clock's now; at the next ticks, with the same shape_time,
    nothing goes out."""
    lcm = DrakeLcm("memq://")
    received = []
    lcm.Subscribe("DLO_POINTS", lambda data: received.append(lcmt_scope.decode(data)))
    builder = DiagramBuilder()
    publisher = builder.AddSystem(ShapePublisher(lcm, "DLO_POINTS", 2, 0.1))
    for port, value in (("dlo_points", [0.0, 0.0, 0.1, 0.0]), ("shape_valid", [1.0])):
        source = builder.AddSystem(ConstantVectorSource(value))
        builder.Connect(source.get_output_port(), publisher.GetInputPort(port))
    shape_time = builder.AddSystem(ConstantVectorSource([4.7]))
    builder.Connect(shape_time.get_output_port(), publisher.GetInputPort("shape_time"))
    simulator = Simulator(builder.Build())
    simulator.get_mutable_context().SetTime(5.0)
    before = time.time()
    simulator.AdvanceTo(5.25)  # Publishes at 5.0, 5.1 and 5.2.
    after = time.time()
    while lcm.HandleSubscriptions(0) > 0:
        pass
    assert len(received) == 1 and publisher.published == 1
    assert before - 0.3 <= received[0].utime * 1e-6 <= after - 0.3 + 1e-6


def test_frames_become_shapes_on_lcm_and_a_failed_frame_sends_nothing(tmp_path):
    """Three frames, two publishing periods each: a U, a frame without the cable's marker
    (blank table), an S; then the folder ends. Only the U and the S are published, once each,
    in order, each within 3 mm mean of its true points; the blank frame and the frames after
    the end are held back."""
    shapes = [
        family_shape("U", DLO1.length, DLO1.num_points, translation=(0.1, 0.0)),
        None,
        family_shape("S", DLO1.length, DLO1.num_points, translation=(0.1, -0.25)),
    ]
    for index, points in enumerate(shapes):
        path = tmp_path / f"{index}.png"
        if points is None:
            cv2.imwrite(str(path), np.full((480, 640, 3), (204, 209, 209), np.uint8))
        else:
            write_frame(points, path)
    lcm = DrakeLcm("memq://")
    received = []
    lcm.Subscribe("DLO_POINTS", lambda data: received.append(lcmt_scope.decode(data)))
    source = ImageFolderSource(tmp_path, frame_period=0.1, loop=False, max_age=1.0)
    process = build_camera_shape_process(
        source,
        CAMERA.calibration(centreline_height(DLO1)),
        DLO1,
        lcm=lcm,
        channel="DLO_POINTS",
        period=0.05,
        clamp_offset=0.5 * DLO1.diameter,
    )
    started = time.time()
    run_camera_shape_process(process, 0.575, realtime_rate=0.0)  # publishes at 0, 0.05, ...
    while lcm.HandleSubscriptions(0) > 0:
        pass
    assert len(received) == 2
    assert started <= received[0].utime * 1e-6 < received[1].utime * 1e-6 <= time.time()
    assert (process.publisher.published, process.publisher.held_back) == (2, 8)
    for message, truth in zip(received, (shapes[0], shapes[2]), strict=True):
        estimate = np.array(message.value).reshape(-1, 2)
        assert np.linalg.norm(estimate - truth, axis=1).mean() < 0.003


def test_camera_shapes_command_runs_a_folder_and_names_bad_input(tmp_path, capsys):
    """`dlo-drake camera-shapes` on a folder of one frame publishes it and reports the counts;
    a bad source URI is a one-line error, exit 2."""
    from pathlib import Path

    from dlo_drake.cli import main

    write_frame(
        family_shape("U", DLO1.length, DLO1.num_points, translation=(0.1, 0.0)), tmp_path / "0.png"
    )
    CAMERA.calibration(centreline_height(DLO1)).save(tmp_path / "cal.yaml")
    lcm_file = Path(__file__).parents[2] / "diagrams" / "iiwa_lcm.yaml"
    common = ["camera-shapes", str(lcm_file), "--scenario", "U1", "--lcm-url", "memq://"]
    common += ["--calibration", str(tmp_path / "cal.yaml")]
    frames = ["--source", f"folder:{tmp_path}", "--rate", "10", "--duration", "0.25"]
    assert main(common + frames) == 0
    assert "1 shapes published, 2 held back" in capsys.readouterr().err
    assert main([*common, "--source", "camera:0"]) == 2
    assert "frame source 'camera:0'" in capsys.readouterr().err
