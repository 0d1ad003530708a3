import numpy as np
import pytest
from pydrake.geometry import SceneGraph
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from dlo_drake.dlo import DLO1
from dlo_drake.dlo_geometry import PIECE_LENGTH, add_dlo_geometry, subdivisions
from dlo_drake.geometry import smooth_centreline
from dlo_drake.perception.camera import TopCamera, add_scene_camera, centreline_height
from dlo_drake.shapes import family_shape

CAMERA = TopCamera(center=[0.35, 0.02], height=1.3, yaw_deg=90.0, pixel_samples=1)  # pixel centres


def test_subdivisions_keep_pieces_at_most_the_piece_length():
    assert subdivisions(0.7 / 9) == 8 and subdivisions(PIECE_LENGTH) == 1
    assert subdivisions(0.7 / 79) == 1 and subdivisions(0.0101) == 2


def render_labels(points):
    """The label image (1 = cable) of a top camera over the DLO lying in `points`, and the
    camera's calibration on the cable's centreline plane."""
    builder = DiagramBuilder()
    scene_graph = builder.AddSystem(SceneGraph())
    source = builder.AddSystem(ConstantVectorSource(points.reshape(-1)))
    height = centreline_height(DLO1)
    geometry = add_dlo_geometry(builder, scene_graph, DLO1, source.get_output_port(), height)
    sensor = add_scene_camera(builder, scene_graph, CAMERA, "camera", lights=[])
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    labels = sensor.label_image_output_port().Eval(sensor.GetMyContextFromRoot(context))
    return np.asarray(labels.data)[:, :, 0], CAMERA.calibration(height), geometry


@pytest.mark.parametrize("family", ["U", "S", "M"])
def test_the_tube_follows_the_smooth_centreline_without_gaps_or_kinks(family):
    """Every pixel on the smooth centreline through the points is cable (no gap opens at a
    joint), and so is every pixel up to 0.6 d/2 to either side; 1.6 d/2 out it is not (the
    tube is no wider at its joints and does not kink outwards at the masses)."""
    points = family_shape(family, DLO1.length, DLO1.num_points, translation=(0.1, 0.0))
    labels, calibration, geometry = render_labels(points)
    assert len(geometry._frames) == (DLO1.num_points - 1) * subdivisions(DLO1.segment_length)
    curve = smooth_centreline(points, 64)
    tangent = np.gradient(curve, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    radius = 0.5 * DLO1.diameter

    def label_at(offset):
        u, v = np.rint(calibration.to_pixels(curve + offset * radius * normal)).astype(int).T
        return labels[v, u]

    for offset in (0.0, -0.6, 0.6):
        assert np.all(label_at(offset) == 1), offset
    interior = slice(64, -64)  # away from the rounded ends
    for offset in (-1.6, 1.6):
        assert np.all(label_at(offset)[interior] != 1), offset


def test_the_end_capsules_end_at_the_end_points():
    """The cable's rounded ends reach d/2 past its first and last points, along the end
    segments."""
    points = family_shape("L", DLO1.length, DLO1.num_points, translation=(0.1, 0.1))
    labels, calibration, _ = render_labels(points)
    radius = 0.5 * DLO1.diameter
    for end, inner in ((0, 1), (-1, -2)):
        outward = points[end] - points[inner]
        outward /= np.linalg.norm(outward)
        for depth, expected in ((radius - 0.0015, True), (radius + 0.0015, False)):
            u, v = np.rint(calibration.to_pixels(points[end] + depth * outward)).astype(int)
            assert (labels[v, u] == 1) == expected, (end, depth)
