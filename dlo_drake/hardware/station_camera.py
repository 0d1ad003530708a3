"""The fake station's camera: frames of the whole station (arms, tools, table, gantry and the
DLO) seen by a `TopCamera` (by default the iiwa station's FRONT_CAMERA), published on LCM as
JPEG drake.lcmt_image_array, as a camera driver would (`dlo-drake fake-station --camera`).

The frames are rendered in a process of their own. A render of the station with VTK on a CPU
takes far longer than the arms' 5 ms status period and holds Python's GIL throughout: rendered
in the station's process, it would stop the arms' status past the controller's 100 ms status
watchdog. So the station only writes a snapshot of what the camera sees (its time, the plant's
joint positions and the DLO points) into shared memory every frame period
(`SceneSnapshotWriter`); the camera process poses a copy of the scene (`StationScene`) from the
newest snapshot, renders it, stamps the frame with the snapshot's wall-clock time (µs since the
Unix epoch: the capture instant, as a camera driver stamps its frames) and publishes it. A
snapshot that arrives while a frame renders replaces the waiting one: a slow render lowers the
frame rate, never the station's pace; frames arrive a render's time after the instant they show,
like a real camera's. The camera process runs at a lower priority (nice +5): on a busy machine
the arms' status comes first and the frames come later or fewer.
The frame rate and render cost are measured by `benchmarks/frame_sources.py`.

The camera process ignores SIGINT (a terminal's Ctrl-C goes to the station, which stops it) and
ends when the station closes it or exits.
"""

import dataclasses
import multiprocessing
import os
import signal
import time

import numpy as np
from pydrake.lcm import DrakeLcm
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from dlo_drake.dlo import DloParams
from dlo_drake.dlo_geometry import add_dlo_geometry
from dlo_drake.perception.calibration import PlaneCalibration
from dlo_drake.perception.camera import TopCamera, add_scene_camera
from dlo_drake.perception.lcm_images import encode_image_array
from dlo_drake.plants.arm_rig import load_directives
from dlo_drake.plants.iiwa_station import FRONT_CAMERA

_WAIT_S = 0.2  # The camera process's longest wait for a snapshot before it checks for a stop, s.
_NICE_INCREMENT = 5  # The camera process's priority below the station's.
# How long `close` waits for the camera process to end, s: one still starting (importing pydrake,
# building its scene: seconds, tens on a loaded machine) ends only once it sees the stop.
_CLOSE_TIMEOUT_S = 30.0


@dataclasses.dataclass(frozen=True)
class CameraFeed:
    """What the fake station's camera publishes.

    Args:
        channel: the LCM channel of the frames.
        rate: frames per second, Hz (> 0); a render slower than 1 / rate lowers it.
        camera: the camera's pose and intrinsics.
        quality: JPEG quality, 1..100 (90: about 27 kB a 640x480 frame).
    """

    channel: str = "DLO_CAMERA"
    rate: float = 5.0
    camera: TopCamera = dataclasses.field(default_factory=lambda: dataclasses.replace(FRONT_CAMERA))
    quality: int = 90

    def __post_init__(self):
        if not (np.isfinite(self.rate) and self.rate > 0):
            raise ValueError(
                f"the camera rate must be a number of frames per second > 0, got {self.rate}"
            )
        if not self.channel or any(c.isspace() for c in self.channel):
            raise ValueError(
                f"the camera channel must be a name without spaces, got {self.channel!r}"
            )

    def calibration(self, plane_height: float) -> PlaneCalibration:
        """Pixels of its frames <-> metres on the plane z = plane_height (the DLO's)."""
        return self.camera.calibration(plane_height)


@dataclasses.dataclass(frozen=True)
class CameraStats:
    """What the camera process did: `frames` rendered and sent (each counted just before it is
    published, so never fewer than any listener has received) out of `snapshots` taken, and the
    time of a frame's render + JPEG encoding, s (mean and max; nan before any)."""

    frames: int
    snapshots: int
    mean_frame_s: float
    max_frame_s: float


class StationScene:
    """The station's perception scene, posed from a snapshot and rendered by `camera`: the
    plant of `directives` (arms, tools, table, gantry) and the DLO's capsules at
    `clamp_height`, exactly as the station's own SceneGraph holds them.

    Args:
        directives: the station's model directives (path or package:// URL).
        params: the DLO.
        clamp_height: the DLO plane's height above the table, m.
        camera: the camera.
    """

    def __init__(self, directives: str, params: DloParams, clamp_height: float, camera: TopCamera):
        builder = DiagramBuilder()
        self.plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
        load_directives(self.plant, directives)
        self._points = builder.AddNamedSystem(
            "dlo_points", ConstantVectorSource(np.zeros(2 * params.num_points))
        )
        add_dlo_geometry(builder, scene_graph, params, self._points.get_output_port(), clamp_height)
        self._sensor = add_scene_camera(builder, scene_graph, camera, "camera")
        self._diagram = builder.Build()
        self._context = self._diagram.CreateDefaultContext()

    def render(self, positions: np.ndarray, points: np.ndarray) -> np.ndarray:
        """The frame with the plant at `positions` (rad) and the DLO at `points` (2N, m), as
        `(H, W, 4)` uint8 RGBA."""
        self.plant.SetPositions(self.plant.GetMyMutableContextFromRoot(self._context), positions)
        self._points.get_mutable_source_value(
            self._points.GetMyMutableContextFromRoot(self._context)
        ).SetFromVector(points)
        image = self._sensor.GetOutputPort("color_image").Eval(
            self._sensor.GetMyContextFromRoot(self._context)
        )
        return image.data.copy()


class _SharedSnapshot:
    """The newest snapshot in shared memory: [sequence, capture time (s since the Unix epoch),
    positions, points]; `fresh` is set on every write."""

    def __init__(self, context, num_positions: int, num_points: int):
        self._num_positions = num_positions
        self._values = context.Array("d", 2 + num_positions + 2 * num_points)
        self.fresh = context.Event()

    def write(self, captured_s: float, positions: np.ndarray, points: np.ndarray) -> None:
        with self._values.get_lock():
            self._values[0] += 1
            self._values[1] = captured_s
            self._values[2:] = np.concatenate([positions, points]).tolist()
        self.fresh.set()

    def read(self) -> tuple[int, float, np.ndarray, np.ndarray]:
        """(sequence, capture time in s since the epoch, positions, points); sequence 0 before
        the first write."""
        with self._values.get_lock():
            values = np.array(self._values[:])
        split = 2 + self._num_positions
        return int(values[0]), float(values[1]), values[2:split], values[split:]


class SceneSnapshotWriter(LeafSystem):
    """Every ``period`` s, hands the camera process what it must render: the wall-clock time
    (the capture instant), the plant's positions (the first `num_positions` entries of
    ``plant_state``) and ``dlo_points`` (2N, m). Never waits for the camera.

    .. pydrake_system::

        name: SceneSnapshotWriter
        input_ports:
        - plant_state
        - dlo_points
    """

    def __init__(
        self,
        snapshot: _SharedSnapshot,
        num_positions: int,
        num_states: int,
        num_points: int,
        period: float,
    ):
        super().__init__()
        self._snapshot = snapshot
        self._num_positions = num_positions
        self._state = self.DeclareVectorInputPort("plant_state", num_states)
        self._points = self.DeclareVectorInputPort("dlo_points", 2 * num_points)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._write)

    def _write(self, context):
        positions = self._state.Eval(context)[: self._num_positions]
        self._snapshot.write(time.time(), positions, self._points.Eval(context))


class StationCamera:
    """The camera process of a fake station and the snapshot it renders from.

    Add `snapshot_writer(...)` to the station's diagram, connect its inputs, then `start()`;
    `close()` (or a ``with`` block) ends the process.

    Args:
        feed: what to publish, where.
        lcm_url: the LCM URL of the frames.
        directives, params, clamp_height: the station's scene (see StationScene).
        num_positions: the station plant's number of positions.
    """

    def __init__(
        self,
        feed: CameraFeed,
        lcm_url: str,
        directives: str,
        params: DloParams,
        clamp_height: float,
        num_positions: int,
    ):
        self.feed = feed
        self._mp = multiprocessing.get_context(
            "spawn"
        )  # A fresh interpreter: no forked LCM or VTK.
        self._snapshot = _SharedSnapshot(self._mp, num_positions, params.num_points)
        self._stats = self._mp.Array("d", [0.0, 0.0, 0.0])  # frames, total and max frame s.
        self._stop = self._mp.Event()
        self._num_positions = num_positions
        self._num_points = params.num_points
        self._process = self._mp.Process(
            target=_camera_main,
            args=(
                self._snapshot,
                self._stats,
                self._stop,
                feed,
                lcm_url,
                directives,
                params,
                clamp_height,
            ),
            name=f"camera on {feed.channel}",
            daemon=True,
        )

    def snapshot_writer(self, num_states: int) -> SceneSnapshotWriter:
        """The station's side: a system writing snapshots at the feed's rate."""
        return SceneSnapshotWriter(
            self._snapshot, self._num_positions, num_states, self._num_points, 1.0 / self.feed.rate
        )

    def start(self) -> None:
        """Start the camera process (SIGINT ignored in it: the station handles Ctrl-C)."""
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)  # Inherited through exec.
        try:
            self._process.start()
        finally:
            signal.signal(signal.SIGINT, previous)

    @property
    def pid(self) -> int | None:
        """The camera process's id, None before `start`."""
        return self._process.pid

    @property
    def exitcode(self) -> int | None:
        """The camera process's exit code, None while it runs (or before `start`)."""
        return self._process.exitcode

    def stats(self) -> CameraStats:
        """What the camera process did so far."""
        with self._stats.get_lock():
            frames, total, longest = self._stats[:]
        sequence = self._snapshot.read()[0]
        mean = total / frames if frames else float("nan")
        return CameraStats(int(frames), sequence, mean, longest if frames else float("nan"))

    def close(self) -> None:
        """Stop the camera process and wait for it (killed after _CLOSE_TIMEOUT_S); idempotent."""
        if self._process.pid is None:
            return
        self._stop.set()
        self._snapshot.fresh.set()
        self._process.join(_CLOSE_TIMEOUT_S)
        if self._process.is_alive():
            self._process.kill()
            self._process.join()

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()


def _camera_main(snapshot, stats, stop, feed, lcm_url, directives, params, clamp_height) -> None:
    """The camera process: render the newest snapshot, publish it, until stopped or orphaned."""
    os.nice(_NICE_INCREMENT)
    if stop.is_set():  # Stopped while it started: no scene to build.
        return
    scene = StationScene(directives, params, clamp_height, feed.camera)
    lcm = DrakeLcm(lcm_url)
    station = multiprocessing.parent_process()
    rendered = 0
    while not stop.is_set() and station.is_alive():
        if not snapshot.fresh.wait(_WAIT_S):
            continue
        snapshot.fresh.clear()
        sequence, captured_s, positions, points = snapshot.read()
        if sequence == rendered or stop.is_set():
            continue
        rendered = sequence
        started = time.perf_counter()
        rgba = scene.render(positions, points)
        data = encode_image_array(rgba, round(captured_s * 1e6), order="rgba", quality=feed.quality)
        elapsed = time.perf_counter() - started
        # Counted before it is sent: whoever has received n frames reads stats of at least n.
        with stats.get_lock():
            stats[0] += 1
            stats[1] += elapsed
            stats[2] = max(stats[2], elapsed)
        lcm.Publish(feed.channel, data)
