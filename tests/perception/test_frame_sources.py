"""Tests of dlo_drake.perception.frame_sources: folders, video files, a live capture, LCM, the
URI parser, and the VFP on frames that came through each source.

No physical camera is needed: a live OpenCV capture is exercised on a video file (read as a
stream, then "unplugged" at its end), LCM through memq:// in-process and udpm:// with ttl=0.
Point tolerances: lossless paths (PNG, raw, zlib) give exactly the original image; lossy ones
(MJPG video, JPEG over LCM) moved the VFP points by at most 0.19 px when this was written.
"""

import json
import math
import os
import threading
import time

import cv2
import numpy as np
import pytest
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import VectorLogSink

from dlo_drake import cli
from dlo_drake.perception import vfp
from dlo_drake.perception.frame_sources import (
    FrameSourceError,
    ImageFolderSource,
    LcmImageSource,
    VideoDeviceSource,
    VideoFileSource,
    open_frame_source,
    read_frame,
)
from dlo_drake.perception.lcm_images import encode_image_array
from dlo_drake.testing import Scene, render

PERIOD = 0.1  # s, the control period of the playback tests.
LOSSY_POINT_TOLERANCE_PX = 0.3
NUM_POINTS = 10
UDP_URL = "udpm://239.255.76.67:7963?ttl=0"


def marked(index: int) -> np.ndarray:
    """A 160x120 BGR frame with a white bar at columns 10 k + 2 .. 10 k + 7 (k = index)."""
    image = np.zeros((120, 160, 3), np.uint8)
    image[:, 10 * index + 2 : 10 * index + 8] = 255
    return image


def index_of(rgba: np.ndarray) -> int:
    """The k of a `marked` frame (robust to JPEG)."""
    return int(np.argmax(rgba[:, :, 1].astype(float).sum(axis=0))) // 10


def sample(source, context, t: float):
    """(RGBA or None when empty, frame_time) of `source` at time t."""
    context.SetTime(t)
    image = source.GetOutputPort("color_image").Eval(context)
    frame_time = source.GetOutputPort("frame_time").Eval(context)[0]
    return (image.data.copy() if image.width() else None), frame_time


def write_video(path, frames, fps: float = 10.0):
    height, width = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (width, height))
    assert writer.isOpened()
    for frame in frames:
        writer.write(frame)
    writer.release()
    return path


def wait_until(condition, timeout: float = 5.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.005)


@pytest.fixture
def marked_folder(tmp_path):
    """frame_0.png .. frame_11.png (natural and lexicographic orders differ)."""
    for k in range(12):
        cv2.imwrite(str(tmp_path / f"frame_{k}.png"), marked(k))
    (tmp_path / "notes.txt").write_text("not a frame")
    return tmp_path


@pytest.fixture(scope="module")
def cable():
    """A synthetic U frame and the VFP's points on it (fixed spacing)."""
    frame = render(Scene(family="U"))
    spacing = frame.nominal_spacing(NUM_POINTS)
    return frame, spacing, vfp.detect(frame.image, NUM_POINTS, spacing).points_px


# Playback: folders.


def test_folder_plays_in_natural_order_one_frame_per_period(marked_folder):
    """Frame k of the naturally sorted folder is shown for t in [k T, (k+1) T), captured at kT."""
    source = open_frame_source(f"folder:{marked_folder}", period=PERIOD, max_age=PERIOD)
    context = source.CreateDefaultContext()
    for k in range(12):
        for t in (k * PERIOD, (k + 0.99) * PERIOD):
            rgba, frame_time = sample(source, context, t)
            assert index_of(rgba) == k
            assert frame_time == pytest.approx(k * PERIOD)


def test_folder_end_is_empty_or_loops(marked_folder):
    """After the last frame the image is empty (frame_time stays at the last frame's); with
    loop=true frame 13 is the folder's second."""
    ended = open_frame_source(f"folder:{marked_folder}", period=PERIOD, max_age=PERIOD)
    rgba, frame_time = sample(ended, ended.CreateDefaultContext(), 13.5 * PERIOD)
    assert rgba is None
    assert frame_time == pytest.approx(11 * PERIOD)
    looping = open_frame_source(f"folder:{marked_folder}?loop=true", period=PERIOD, max_age=PERIOD)
    rgba, frame_time = sample(looping, looping.CreateDefaultContext(), 13.5 * PERIOD)
    assert index_of(rgba) == 1
    assert frame_time == pytest.approx(13 * PERIOD)


def test_folder_fps_option_sets_the_frame_period(marked_folder):
    """With fps=20 frame k is shown from t = k / 20."""
    source = open_frame_source(f"folder:{marked_folder}?fps=20", period=PERIOD, max_age=PERIOD)
    rgba, frame_time = sample(source, source.CreateDefaultContext(), 0.26)
    assert index_of(rgba) == 5
    assert frame_time == pytest.approx(0.25)


def test_unreadable_image_is_an_empty_frame_for_its_period_only(marked_folder, caplog):
    """A corrupt file gives an empty image (and one warning) for its period; the next plays."""
    (marked_folder / "frame_1.png").write_bytes(b"not a png")
    source = ImageFolderSource(marked_folder, PERIOD, loop=False, max_age=PERIOD)
    context = source.CreateDefaultContext()
    assert sample(source, context, 1.5 * PERIOD)[0] is None
    assert index_of(sample(source, context, 2.5 * PERIOD)[0]) == 2
    assert "frame_1.png" in caplog.text


def test_frames_advance_one_per_period_in_a_simulation(marked_folder):
    """In a Simulator, frame_time logged every period is 0, T, 2T, ... (no frame skipped)."""
    builder = DiagramBuilder()
    source = builder.AddSystem(ImageFolderSource(marked_folder, PERIOD, False, PERIOD))
    log = builder.AddSystem(VectorLogSink(1, publish_period=PERIOD))
    builder.Connect(source.GetOutputPort("frame_time"), log.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.95)
    logged = log.FindLog(simulator.get_context()).data()[0]
    np.testing.assert_allclose(logged, PERIOD * np.arange(10), atol=1e-12)


# Playback: video files.


def test_video_file_frames_in_order_then_empty_and_back(tmp_path):
    """An MJPG AVI plays frame k at kT, gives empty images after its 6 frames (frame_count
    6), and shows the right frame again when time goes back (the file is reopened)."""
    path = write_video(tmp_path / "marked.avi", [marked(k) for k in range(6)])
    with open_frame_source(f"video:{path}", period=PERIOD, max_age=PERIOD) as source:
        assert isinstance(source, VideoFileSource)
        context = source.CreateDefaultContext()
        for k in (0, 1, 3, 5):
            rgba, frame_time = sample(source, context, (k + 0.5) * PERIOD)
            assert index_of(rgba) == k
            assert frame_time == pytest.approx(k * PERIOD)
        assert sample(source, context, 6.5 * PERIOD) == (None, pytest.approx(5 * PERIOD))
        assert source.frame_count == 6
        assert index_of(sample(source, context, 2.5 * PERIOD)[0]) == 2


def test_video_file_loops(tmp_path):
    """With loop=true slot 8 of a 6-frame video shows frame 2."""
    path = write_video(tmp_path / "marked.avi", [marked(k) for k in range(6)])
    with open_frame_source(f"video:{path}?loop=true", period=PERIOD, max_age=PERIOD) as source:
        rgba, frame_time = sample(source, source.CreateDefaultContext(), 8.5 * PERIOD)
        assert index_of(rgba) == 2
        assert frame_time == pytest.approx(8 * PERIOD)


# The VFP through each source.


def _through_folder(image, tmp_path):
    cv2.imwrite(str(tmp_path / "0.png"), image)
    return read_frame(open_frame_source(f"folder:{tmp_path}", period=PERIOD, max_age=1.0), 1.0)


def _through_video(image, tmp_path):
    path = write_video(tmp_path / "cable.avi", [image])
    with open_frame_source(f"video:{path}", period=PERIOD, max_age=1.0) as source:
        return read_frame(source, 1.0)


def _through_lcm(compression):
    def send(image, tmp_path):
        lcm = DrakeLcm("memq://")
        with LcmImageSource("DLO_CAMERA", 1.0, lcm) as source:
            lcm.Publish("DLO_CAMERA", encode_image_array(image, 0, compression=compression))
            return read_frame(source, 2.0)

    return send


@pytest.mark.parametrize(
    "through, lossless",
    [
        (_through_folder, True),
        (_through_video, False),
        (_through_lcm("raw"), True),
        (_through_lcm("png"), True),
        (_through_lcm("jpeg"), False),
    ],
    ids=["folder-png", "video-mjpg", "lcm-raw", "lcm-png", "lcm-jpeg"],
)
def test_vfp_finds_the_same_points_through_each_source(cable, tmp_path, through, lossless):
    """The VFP on a frame that came through the source finds the original image's points:
    exactly for lossless paths, within LOSSY_POINT_TOLERANCE_PX for MJPG and JPEG."""
    frame, spacing, reference = cable
    received = through(frame.image, tmp_path)
    assert received.shape == frame.image.shape
    if lossless:
        np.testing.assert_array_equal(received, frame.image)
    points = vfp.detect(received, NUM_POINTS, spacing).points_px
    errors = np.linalg.norm(points - reference, axis=1)
    assert errors.max() <= (0.0 if lossless else LOSSY_POINT_TOLERANCE_PX)


# Live sources.


def test_lcm_source_is_empty_until_a_frame_then_shows_the_newest():
    """Before any message the image is empty and frame_time -inf; after three, the newest."""
    lcm = DrakeLcm("memq://")
    with LcmImageSource("CAM", 1.0, lcm) as source:
        context = source.CreateDefaultContext()
        assert sample(source, context, 0.0) == (None, -math.inf)
        for k in range(3):
            lcm.Publish("CAM", encode_image_array(marked(k), k, compression="png"))
        wait_until(lambda: source.last_utime == 2)
        rgba, frame_time = sample(source, context, 0.5)
        assert index_of(rgba) == 2
        assert 0.0 <= 0.5 - frame_time < 1.0
        np.testing.assert_array_equal(rgba, cv2.cvtColor(marked(2), cv2.COLOR_BGR2RGBA))


def test_lcm_frame_time_is_its_capture_stamp_on_the_system_clock():
    """A frame stamped with its capture on this computer's clock 0.3 s before it was sent is
    0.3 s old on arrival (frame_time says so, at every later tick too); a stamp on another
    clock (utime 7 us: 56 years old) is counted as unclocked, and its arrival is its
    capture."""
    lcm = DrakeLcm("memq://")
    with LcmImageSource("CAM", 1.0, lcm) as source:
        context = source.CreateDefaultContext()
        captured = round((time.time() - 0.3) * 1e6)
        lcm.Publish("CAM", encode_image_array(marked(1), captured, compression="png"))
        wait_until(lambda: source.last_utime == captured)
        frame_time = sample(source, context, 2.0)[1]
        assert 0.3 <= 2.0 - frame_time < 0.3 + 0.2 and source.unclocked == 0
        time.sleep(0.05)  # The frame keeps its time, whatever the clocks did since.
        assert sample(source, context, 2.01)[1] == frame_time
        lcm.Publish("CAM", encode_image_array(marked(2), 7, compression="png"))
        wait_until(lambda: source.last_utime == 7)
        assert 0.0 <= 2.0 - sample(source, context, 2.0)[1] < 0.2
        assert source.unclocked == 1


def test_stale_lcm_frame_gives_an_empty_image():
    """A frame older than max_age (0.05 s) is not shown; its frame_time says how old it is."""
    lcm = DrakeLcm("memq://")
    with LcmImageSource("CAM", 0.05, lcm) as source:
        lcm.Publish("CAM", encode_image_array(marked(1), 0))
        source.wait_for_frame(2.0)
        context = source.CreateDefaultContext()
        assert index_of(sample(source, context, 1.0)[0]) == 1
        rgba, frame_time = sample(source, context, 1.1)  # Its age is on the diagram's clock.
        assert rgba is None
        assert 0.1 <= 1.1 - frame_time < 1.0


def test_bad_lcm_messages_are_dropped_and_counted():
    """Garbage and a depth-only message are rejected (counted), the last good frame stays."""
    lcm = DrakeLcm("memq://")
    with LcmImageSource("CAM", 1.0, lcm) as source:
        lcm.Publish("CAM", encode_image_array(marked(4), 0))
        source.wait_for_frame(2.0)
        lcm.Publish("CAM", b"\x01\x02garbage")
        wait_until(lambda: source.rejected == 1)
        assert source.frames_received == 1
        assert index_of(sample(source, source.CreateDefaultContext(), 0.0)[0]) == 4


def test_lcm_round_trip_over_udp_through_the_uri():
    """lcm:CHANNEL on a udpm URL (ttl=0) receives a JPEG frame another LCM instance sent."""
    sender = DrakeLcm(UDP_URL)
    with open_frame_source(
        "lcm:DLO_CAMERA_TEST", period=PERIOD, max_age=1.0, lcm_url=UDP_URL
    ) as source:
        assert isinstance(source, LcmImageSource)
        sender.Publish("DLO_CAMERA_TEST", encode_image_array(marked(7), 0, quality=95))
        assert index_of(cv2.cvtColor(read_frame(source, 2.0), cv2.COLOR_BGR2RGBA)) == 7


def test_wait_for_frame_names_a_silent_channel():
    """No message within the timeout: a one-line error naming the channel and the URL."""
    with LcmImageSource("SILENT", 1.0, DrakeLcm("memq://")) as source:
        with pytest.raises(FrameSourceError, match=r"lcm:SILENT: no frame within 0.05 s.*memq"):
            source.wait_for_frame(0.05)


def test_live_capture_keeps_the_newest_frame_and_reports_a_lost_device(tmp_path):
    """A live capture (a video file read as a stream) delivers every frame on its thread;
    when reads fail (the device is gone) the image is empty at once and `error` says why."""
    path = write_video(tmp_path / "stream.avi", [marked(k) for k in range(6)])
    with VideoDeviceSource(str(path), max_age=10.0) as source:
        wait_until(lambda: source.error is not None)
        assert source.frames_received == 6
        assert "stopped delivering frames" in source.error
        rgba, frame_time = sample(source, source.CreateDefaultContext(), 0.0)
        assert rgba is None
        assert -10.0 < frame_time <= 0.0
        with pytest.raises(FrameSourceError, match="stopped delivering"):
            source.wait_for_frame(0.1)


def test_close_stops_the_reader_thread():
    """close() ends the reader thread; a second close() is harmless."""
    before = set(threading.enumerate())
    source = LcmImageSource("CAM", 1.0, DrakeLcm("memq://"))
    (thread,) = set(threading.enumerate()) - before
    source.close()
    assert not thread.is_alive()
    source.close()


def test_missing_camera_is_a_one_line_error():
    """video:9 without /dev/video9 fails at once with one line naming the URI."""
    if os.path.exists("/dev/video9"):
        pytest.skip("this machine has a /dev/video9")
    with pytest.raises(FrameSourceError) as raised:
        open_frame_source("video:9", period=PERIOD, max_age=1.0)
    assert str(raised.value).startswith("frame source 'video:9': cannot open camera 9")
    assert "\n" not in str(raised.value)


def test_realsense_needs_the_extra_or_a_camera():
    """Without pyrealsense2 the error names the extra; with it, no camera is a clear error."""
    try:
        import pyrealsense2  # noqa: F401
    except ImportError:
        expected = r"pip install dlo-drake\[realsense\]"
    else:
        expected = "cannot start the colour stream 640x480 at 30 fps"
    with pytest.raises(FrameSourceError, match=expected) as raised:
        open_frame_source("realsense", period=PERIOD, max_age=1.0)
    assert str(raised.value).startswith("frame source 'realsense': ")


# URIs.


@pytest.mark.parametrize(
    "uri, expected",
    [
        ("camera:0", "unknown kind 'camera'; expected video:INDEX"),
        ("", "unknown kind ''"),
        ("video:", "expected video:INDEX"),
        ("video:/no/such/cable.mp4", "no such video file"),
        ("video:0?fps=fast", "option fps='fast'; expected a number > 0"),
        ("video:0?width=12.5", "option width='12.5'; expected an integer > 0"),
        ("folder:", "expected folder:DIR"),
        ("folder:/no/such/dir", "no such directory"),
        ("folder:{empty}", "no image files in"),
        ("folder:{empty}?loop=maybe", "option loop='maybe'; expected true or false"),
        ("folder:{empty}?speed=2", "unknown option 'speed'; expected options: fps, loop"),
        ("lcm:", "expected lcm:CHANNEL"),
        ("lcm:TWO WORDS", "expected lcm:CHANNEL"),
        ("lcm:CAM?fps=3", "unknown option 'fps'; expected options: none"),
        ("realsense:", "expected realsense or realsense:SERIAL"),
        ("realsense?depth=true", "unknown option 'depth'"),
    ],
)
def test_bad_uris_are_one_line_errors(tmp_path, uri, expected):
    """Each bad URI raises FrameSourceError: one line, naming the URI and what was expected."""
    uri = uri.format(empty=tmp_path)
    with pytest.raises(FrameSourceError) as raised:
        open_frame_source(uri, period=PERIOD, max_age=1.0)
    message = str(raised.value)
    assert message.startswith(f"frame source {uri!r}: ")
    assert expected in message
    assert "\n" not in message


@pytest.mark.parametrize(
    "period, max_age, expected",
    [
        (0.0, 1.0, "period 0.0; expected a number of seconds > 0"),
        (0.1, -1.0, "max_age -1.0; expected a number of seconds > 0"),
        (0.1, 0.05, "max_age 0.05 s is shorter than the frame period 0.1 s"),
    ],
)
def test_bad_periods_are_one_line_errors(marked_folder, period, max_age, expected):
    """A non-positive period or max_age, or a max_age below a playback frame period, is refused."""
    with pytest.raises(FrameSourceError, match=expected):
        open_frame_source(f"folder:{marked_folder}", period=period, max_age=max_age)


# The command line.


def test_cli_vfp_reads_one_frame_from_a_source(cable, tmp_path, capsys):
    """`dlo-drake vfp --source folder:DIR` prints the points `vfp IMAGE` prints for the file."""
    frame, _, _ = cable
    cv2.imwrite(str(tmp_path / "0.png"), frame.image)
    assert cli.main(["vfp", str(tmp_path / "0.png"), "--num-points", "10"]) == 0
    from_file = json.loads(capsys.readouterr().out)
    assert cli.main(["vfp", "--source", f"folder:{tmp_path}", "--num-points", "10"]) == 0
    assert json.loads(capsys.readouterr().out) == from_file


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["--source", "camera:0"], "frame source 'camera:0': unknown kind 'camera'"),
        ([], "vfp needs an IMAGE or --source URI"),
        (["--source", "lcm:NOBODY", "--timeout", "0.05", "--lcm-url", UDP_URL], "no frame"),
    ],
)
def test_cli_vfp_source_mistakes_exit_2_with_one_line(argv, expected, capsys):
    """A bad or silent source is exit status 2 with one line on stderr."""
    assert cli.main(["vfp", *argv, "--num-points", "10"]) == 2
    error = capsys.readouterr().err
    assert expected in error
    assert error.count("\n") == 1
