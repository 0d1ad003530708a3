"""The fake station's camera: the scene it renders and its process, over udpm with ttl=0."""

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from drake import lcmt_image, lcmt_image_array, lcmt_scope
from lcm_ports import free_udpm_url
from pydrake.lcm import DrakeLcm

from dlo_drake.cli import main
from dlo_drake.hardware.fake_station import FakeStation
from dlo_drake.hardware.station_camera import CameraFeed, StationScene
from dlo_drake.perception.calibration import PlaneCalibration
from dlo_drake.perception.lcm_images import decode_color_image
from dlo_drake.plants.iiwa_station import FRONT_CAMERA, IiwaStation
from dlo_drake.scenario import IiwaLcm, IiwaSim, load_scenario
from dlo_drake.task import task_shapes

ROOT = Path(__file__).parents[2]
FIRST_FRAME_TIMEOUT_S = 60.0  # The camera process imports pydrake and builds its scene first.


def u1():
    """The U1 scenario's DLO and its initial shape."""
    scenario = load_scenario(ROOT / "diagrams" / "iiwa_lcm.yaml", "U1")
    return scenario.dlo_params(), task_shapes(scenario)[0]


def station_frame_and_state():
    """The in-process IiwaStation's camera frame at its initial state, its plant's positions
    and its DLO points."""
    params, initial = u1()
    station = IiwaStation(IiwaSim(), params, initial, camera=FRONT_CAMERA)
    context = station.diagram.CreateDefaultContext()
    station.set_initial_state(context)
    frame = station.diagram.GetOutputPort("color_image").Eval(context).data.copy()
    positions = station.plant.GetPositions(station.plant.GetMyContextFromRoot(context))
    points = station.diagram.GetOutputPort("dlo_points").Eval(context).copy()
    return frame, positions, points


def test_the_scene_renders_exactly_what_the_station_renders():
    """Posed from the station's positions and DLO points, the camera process's scene gives
    the in-process station camera's frame pixel for pixel; a moved DLO changes it."""
    frame, positions, points = station_frame_and_state()
    params, _ = u1()
    scene = StationScene(IiwaSim().directives, params, IiwaSim().clamp_height, FRONT_CAMERA)
    np.testing.assert_array_equal(scene.render(positions, points), frame)
    moved = points + np.tile([0.0, 0.05], params.num_points)
    assert np.any(scene.render(positions, moved) != frame)


def test_feed_rejects_a_bad_rate_or_channel():
    """A rate <= 0 and a channel with a space are named mistakes."""
    with pytest.raises(ValueError, match="rate"):
        CameraFeed(rate=0.0)
    with pytest.raises(ValueError, match="channel"):
        CameraFeed(channel="DLO CAMERA")


def test_station_publishes_frames_of_its_scene_and_the_truth_elsewhere():
    """With a camera the station sends JPEG frames of its scene (within 3 grey levels mean of
    the in-process render of the same state: the arms hold without commands), each stamped with
    its capture instant on the system clock (µs since the epoch: after the station started,
    before the frame arrived, later than the frame before); the true points go to the truth
    channel and nothing to the shape channel. Closing it ends the camera process with exit
    code 0."""
    frame, _, points = station_frame_and_state()
    params, initial = u1()
    config, url = IiwaLcm(), free_udpm_url()
    listener = DrakeLcm(url)
    received = {"DLO_CAMERA": [], "DLO_TRUTH": [], config.shape_channel: []}
    for channel, messages in received.items():
        listener.Subscribe(channel, lambda data, messages=messages: messages.append(data))
    arrivals = []  # The system clock when each frame was handled, s.
    listener.Subscribe("DLO_CAMERA", lambda data: arrivals.append(time.time()))
    feed = CameraFeed(rate=5.0)
    started = time.time()
    with FakeStation(
        config, params, initial, feed, truth_channel="DLO_TRUTH", lcm_url=url
    ) as station:
        deadline = time.monotonic() + FIRST_FRAME_TIMEOUT_S
        while len(received["DLO_CAMERA"]) < 3 and time.monotonic() < deadline:
            station.run(station.simulator.get_context().get_time() + 0.1)
            listener.HandleSubscriptions(0)
        stats = station.camera_stats()
    assert station.camera.exitcode == 0
    assert len(received["DLO_CAMERA"]) >= 3, stats
    assert received[config.shape_channel] == []
    captured = []
    for data, arrived in zip(received["DLO_CAMERA"], arrivals, strict=True):
        rgba, utime = decode_color_image(data)
        compression = lcmt_image_array.decode(data).images[0].compression_method
        assert compression == lcmt_image.COMPRESSION_METHOD_JPEG
        assert np.mean(np.abs(rgba[:, :, :3].astype(int) - frame[:, :, :3])) < 3.0
        assert started <= utime * 1e-6 <= arrived
        captured.append(utime)
    assert np.all(np.diff(captured) > 0)
    truth = lcmt_scope.decode(received["DLO_TRUTH"][-1])
    np.testing.assert_allclose(truth.value, points, atol=1e-6)
    assert stats.frames >= len(received["DLO_CAMERA"]) and stats.snapshots >= stats.frames
    assert 0.0 < stats.mean_frame_s <= stats.max_frame_s


def test_the_camera_process_ends_with_a_killed_station():
    """A station killed outright (SIGKILL, no clean-up) leaves no camera process behind."""
    script = (
        "import sys, time\n"
        "from dlo_drake.hardware.fake_station import FakeStation\n"
        "from dlo_drake.hardware.station_camera import CameraFeed\n"
        "from dlo_drake.scenario import IiwaLcm, load_scenario\n"
        "from dlo_drake.task import task_shapes\n"
        "scenario = load_scenario('diagrams/iiwa_lcm.yaml', 'U1')\n"
        "station = FakeStation(IiwaLcm(), scenario.dlo_params(), task_shapes(scenario)[0],\n"
        f"    CameraFeed(), lcm_url={free_udpm_url()!r})\n"
        "print(station.camera.pid, flush=True)\n"
        "station.run()\n"
    )
    station = subprocess.Popen(
        [sys.executable, "-c", script], cwd=ROOT, stdout=subprocess.PIPE, text=True
    )
    try:
        camera_pid = int(station.stdout.readline())
    finally:
        station.send_signal(signal.SIGKILL)
        station.wait(20)
    # The camera process checks its parent between frames, once its scene is built: on a
    # loaded machine, importing pydrake and building the scene alone can take tens of seconds.
    deadline = time.monotonic() + 90.0
    while _alive(camera_pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(camera_pid)


def _alive(pid: int) -> bool:
    """Whether `pid` runs (a zombie does not; the camera process's parent is gone, so init
    reaps it)."""
    try:
        status = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return status != "Z"


@pytest.mark.parametrize(
    "options, message",
    [
        (["--camera-rate", "5"], "--camera-rate needs --camera"),
        (["--truth-channel", "DLO_TRUTH"], "--truth-channel needs --camera"),
        (["--camera", "--camera-rate", "0"], "rate must be a number of frames per second > 0"),
        (["--camera", "--camera-pixel-samples", "0"], "pixel_samples: expected an integer in 1..8"),
        (["--camera-pixel-samples", "2"], "--camera-pixel-samples needs --camera"),
        (["--camera", "--truth-channel", "DLO_POINTS"], "must differ from the shape channel"),
        (["--camera", "--camera-calibration", "/no/such/dir/cal.yaml"], "--camera-calibration"),
    ],
)
def test_camera_option_mistakes_are_named(options, message, capsys):
    """A camera option without --camera, a rate <= 0, no pixel samples, the shape channel as
    the truth's, or an unwritable calibration path: exit 2 with one line naming it, before
    anything starts."""
    args = ["fake-station", ROOT / "diagrams" / "iiwa_lcm.yaml", "--scenario", "U1", *options]
    assert main([str(arg) for arg in args]) == 2
    error = capsys.readouterr().err
    assert message in error and "Traceback" not in error


def test_the_calibration_written_is_the_station_camera_s(tmp_path, capsys):
    """`--camera-calibration` writes the calibration of the in-process station's camera (its
    pixels on the DLO plane), and the stop line reports the camera process."""
    path = tmp_path / "camera.yaml"
    args = ["fake-station", ROOT / "diagrams" / "iiwa_lcm.yaml", "--scenario", "U1", "--camera"]
    args += ["--camera-calibration", path, "--duration", "0", "--lcm-url", free_udpm_url()]
    assert main([str(arg) for arg in args]) == 0
    params, initial = u1()
    station = IiwaStation(IiwaSim(), params, initial, camera=FRONT_CAMERA)
    written = PlaneCalibration.load(path)
    np.testing.assert_allclose(written.homography, station.camera_calibration().homography)
    assert written.image_size == (FRONT_CAMERA.width, FRONT_CAMERA.height_px)
    assert "camera process exit code 0" in capsys.readouterr().err
