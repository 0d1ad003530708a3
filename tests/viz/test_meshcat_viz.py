import base64
import html.parser
import re
import struct
from pathlib import Path

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.math import RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from dlo_drake.diagram import build_diagram
from dlo_drake.io.run_record import RunRecord
from dlo_drake.scenario import load_scenario
from dlo_drake.simulation import run
from dlo_drake.task import task_shapes
from dlo_drake.viz import DloMeshcatVisualizer, replay_html

MASS_SPRING = Path(__file__).parents[2] / "diagrams" / "mass_spring.yaml"
PORTS = ("dlo_points", "target_points", "desired_points", "gripper_poses", "planned_shapes")


def u1_record() -> RunRecord:
    """The RunRecord of a real U1 run."""
    return run(load_scenario(MASS_SPRING, "U1"), name="U1").record


@pytest.fixture(scope="module")
def meshcat():
    return Meshcat(MeshcatParams(host="localhost", port=0))


@pytest.fixture(scope="module")
def record():
    return u1_record()


@pytest.fixture(scope="module")
def replay(record, tmp_path_factory):
    """The U1 replay: its path, its text and the Meshcat messages embedded in it."""
    path = replay_html(
        record,
        tmp_path_factory.mktemp("replay") / "u1.html",
        meshcat=Meshcat(MeshcatParams(host="localhost", port=0)),
        frame_rate=8.0,
    )
    text = path.read_text(encoding="utf-8")
    return path, text, embedded_messages(text)


def embedded_messages(text: str) -> list[dict]:
    """The Meshcat commands a static HTML page replays (base64 msgpack in data: URLs)."""
    payloads = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"', text)
    return [msgpack_unpack(base64.b64decode(p)) for p in payloads]


def test_visualizer_publishes_the_closed_loop(meshcat):
    """Wired to the closed loop's exported ports, the visualizer makes every path of its scene
    (one line per intermediary shape) and poses it at every period, into Meshcat's recording."""
    scenario = load_scenario(MASS_SPRING, "U1")
    loop = build_diagram(scenario, *task_shapes(scenario))
    num_points = scenario.dlo.num_points
    period = scenario.controller.period
    builder = DiagramBuilder()
    builder.AddSystem(loop.diagram)
    visualizer = builder.AddSystem(
        DloMeshcatVisualizer(meshcat, num_points=num_points, period=period, prefix="loop")
    )
    for port in PORTS:
        builder.Connect(loop.diagram.GetOutputPort(port), visualizer.GetInputPort(port))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    meshcat.StartRecording(frames_per_second=1.0 / period)
    simulator.AdvanceTo(2.5 * period)
    meshcat.StopRecording()
    meshcat.PublishRecording()
    paths = visualizer.paths
    context = loop.planner.GetMyContextFromRoot(simulator.get_context())
    num_shapes = len(loop.planner.plan(context).shapes)
    assert len(paths["segments"]) == num_points - 1
    assert len(paths["points"]) == num_points
    assert len(paths["planned"]) == num_shapes - 1 > 0
    for role, role_paths in paths.items():
        for path in role_paths:
            assert path.startswith("loop/"), path
            assert meshcat.HasPath(path), f"{role}: {path}"
    (animation,) = [
        m for m in embedded_messages(meshcat.StaticHtml()) if m["type"] == "set_animation"
    ]
    (segment,) = [
        a for a in animation["animations"] if a["path"] == "/drake/loop/dlo_points/segments/0"
    ]
    assert {t["name"]: [k["time"] for k in t["keys"]] for t in segment["clip"]["tracks"]} == {
        ".position": [0, 1, 2],
        ".quaternion": [0, 1, 2],
    }


def test_visualizer_skips_unconnected_inputs(meshcat):
    """With only dlo_points given, a publish draws the DLO and nothing else."""
    visualizer = DloMeshcatVisualizer(meshcat, num_points=5, period=0.1, prefix="alone")
    context = visualizer.CreateDefaultContext()
    points = np.column_stack([np.linspace(0.0, 0.4, 5), np.zeros(5)])
    visualizer.GetInputPort("dlo_points").FixValue(context, points.ravel())
    visualizer.ForcedPublish(context)
    paths = visualizer.paths
    assert all(meshcat.HasPath(p) for p in paths["segments"] + paths["points"] + paths["table"])
    assert not any(
        meshcat.HasPath(p) for p in paths["target"] + paths["desired"] + paths["grippers"]
    )


class _Resources(html.parser.HTMLParser):
    """The src/href attributes of an HTML page's tags and the text of its style elements."""

    def __init__(self):
        super().__init__()
        self.urls, self.styles, self._in_style = [], [], False

    def handle_starttag(self, tag, attrs):
        self.urls += [value for name, value in attrs if name in ("src", "href") and value]
        self._in_style = tag == "style"

    def handle_data(self, data):
        if self._in_style:
            self.styles.append(data)


def test_replay_html_is_self_contained(replay):
    """The replay loads nothing over the network: no tag has a src/href, no style imports or
    links a URL, and the scene is fetched only from data: URLs."""
    path, text, messages = replay
    assert path.exists() and text.startswith("<!DOCTYPE html>")
    resources = _Resources()
    resources.feed(text)
    assert resources.urls == []
    assert not re.search(r"@import|url\(", "".join(resources.styles))
    literals = re.findall(r"""fetch\(\s*["']([a-z]+):""", text)
    assert literals and set(literals) == {"data"}
    assert {m["type"] for m in messages} >= {"set_object", "set_transform", "set_animation"}


def test_replay_html_animates_each_sample(record, replay):
    """The embedded animation holds one frame per recorded sample at the given frame rate, and
    each frame poses the DLO segments, target dashes and grippers of its sample."""
    _, _, messages = replay
    (animation,) = [m for m in messages if m["type"] == "set_animation"]
    tracks = {
        (a["path"], t["name"]): (a["clip"]["fps"], t["keys"])
        for a in animation["animations"]
        for t in a["clip"]["tracks"]
    }
    num_samples, num_points = record.points.shape[:2]

    def keys(path, name):
        fps, found = tracks[(f"/drake/dlo/{path}", name)]
        assert fps == 8.0
        assert [k["time"] for k in found] == list(range(num_samples))
        return np.array([k["value"] for k in found])

    for i in range(num_points - 1):
        middles = 0.5 * (record.points[:, i] + record.points[:, i + 1])
        positions = keys(f"dlo_points/segments/{i}", ".position")
        np.testing.assert_allclose(positions[:, :2], middles, atol=1e-9)
        np.testing.assert_allclose(positions[:, 2], 0.0, atol=1e-12)
        steps = record.points[:, i + 1] - record.points[:, i]
        for (x, y, z, w), step in zip(
            keys(f"dlo_points/segments/{i}", ".quaternion"), steps, strict=True
        ):
            axis = RotationMatrix(Quaternion(w, x, y, z)).matrix()[:, 2]
            np.testing.assert_allclose(axis[:2], step / np.linalg.norm(step), atol=1e-9)
        dashes = keys(f"target_points/dashes/{i}", ".position")
        targets = 0.5 * (record.targets[:, i] + record.targets[:, i + 1])
        np.testing.assert_allclose(dashes[:, :2], targets, atol=1e-9)
    for j in range(2):
        positions = keys(f"gripper_poses/{j + 1}", ".position")
        np.testing.assert_allclose(positions[:, :2], record.gripper_poses[:, 3 * j : 3 * j + 2])


def msgpack_unpack(data: bytes):
    """Decode one MessagePack value (the subset Meshcat writes; no msgpack package needed)."""
    value, end = _unpack(memoryview(data), 0)
    assert end == len(data)
    return value


_FIXED = {
    0xCA: ">f",
    0xCB: ">d",
    0xCC: ">B",
    0xCD: ">H",
    0xCE: ">I",
    0xCF: ">Q",
    0xD0: ">b",
    0xD1: ">h",
    0xD2: ">i",
    0xD3: ">q",
}
_SIZED = {  # Type byte: (length format, kind).
    0xC4: (">B", "bin"),
    0xC5: (">H", "bin"),
    0xC6: (">I", "bin"),
    0xC7: (">B", "ext"),
    0xC8: (">H", "ext"),
    0xC9: (">I", "ext"),
    0xD9: (">B", "str"),
    0xDA: (">H", "str"),
    0xDB: (">I", "str"),
    0xDC: (">H", "array"),
    0xDD: (">I", "array"),
    0xDE: (">H", "map"),
    0xDF: (">I", "map"),
}
_FIXEXT = {0xD4: 1, 0xD5: 2, 0xD6: 4, 0xD7: 8, 0xD8: 16}


def _unpack(b, i):
    t = b[i]
    i += 1
    if t <= 0x7F:
        return t, i
    if t >= 0xE0:
        return t - 0x100, i
    if t <= 0x8F:
        return _items(b, i, t & 0x0F, "map")
    if t <= 0x9F:
        return _items(b, i, t & 0x0F, "array")
    if t <= 0xBF:
        return bytes(b[i : i + (t & 0x1F)]).decode(), i + (t & 0x1F)
    if t in (0xC0, 0xC2, 0xC3):
        return {0xC0: None, 0xC2: False, 0xC3: True}[t], i
    if t in _FIXED:
        return struct.unpack_from(_FIXED[t], b, i)[0], i + struct.calcsize(_FIXED[t])
    if t in _FIXEXT:
        return ("ext", b[i], bytes(b[i + 1 : i + 1 + _FIXEXT[t]])), i + 1 + _FIXEXT[t]
    fmt, kind = _SIZED[t]
    n = struct.unpack_from(fmt, b, i)[0]
    i += struct.calcsize(fmt)
    if kind in ("array", "map"):
        return _items(b, i, n, kind)
    if kind == "ext":
        return ("ext", b[i], bytes(b[i + 1 : i + 1 + n])), i + 1 + n
    raw = bytes(b[i : i + n])
    return (raw.decode() if kind == "str" else raw), i + n


def _items(b, i, n, kind):
    values = []
    for _ in range(n * (2 if kind == "map" else 1)):
        value, i = _unpack(b, i)
        values.append(value)
    if kind == "map":
        return dict(zip(values[::2], values[1::2], strict=True)), i
    return values, i
