"""Tests of dlo_drake.perception.vfp: the virtual feature points on synthetic top-view frames.

Truth comes from `synthetic.py`: the points at the same chord spacing along the drawn
centreline from where it leaves the marker disc. Tolerances are in pixels; the clean-frame
errors measured when these were written were 0.04-0.2 px mean and 0.08-0.32 px max.
"""

import dataclasses
import json

import cv2
import numpy as np
import pytest

from dlo_drake.errors import DloDrakeError
from dlo_drake.perception import vfp, vfp_path
from dlo_drake.perception.calibration import PlaneCalibration
from dlo_drake.testing import Camera, Scene, hairpin, render

NUM_POINTS = 10
HD_CAMERA = Camera(image_size=(1280, 720), focal_px=1100.0, tilt_deg=8.0)


def point_errors(scene: Scene, num_points: int = NUM_POINTS, config=None):
    """(per-point pixel errors against the truth, the result, the frame) at nominal spacing."""
    frame = render(scene)
    spacing = frame.nominal_spacing(num_points)
    result = vfp.detect(frame.image, num_points, spacing, config)
    truth = frame.truth_points(num_points, spacing)
    return np.linalg.norm(result.points_px - truth, axis=1), result, frame


@pytest.mark.parametrize("family", ["U", "S", "L", "M"])
def test_clean_frame_accuracy(family):
    """On a clean 640x480 frame every point lies within 1 px of the truth, 0.5 px on average."""
    errors, result, _ = point_errors(Scene(family=family))
    assert result.points_px.shape == (NUM_POINTS, 2)
    assert errors.mean() < 0.5
    assert errors.max() < 1.0


def test_hd_tilted_frame_accuracy():
    """A 1280x720 frame from a camera tilted 8 degrees gives points within 1 px of the truth."""
    scene = Scene(family="S", camera=HD_CAMERA, cable_width_px=9.0, marker_radius_px=18.0)
    errors, _, _ = point_errors(scene)
    assert errors.mean() < 0.5
    assert errors.max() < 1.0


def test_points_are_at_the_requested_chord():
    """Consecutive points are exactly spacing_px apart (the circle crossing is interpolated)."""
    _, result, _ = point_errors(Scene(family="M"))
    chords = np.linalg.norm(np.diff(result.points_px, axis=0), axis=1)
    np.testing.assert_allclose(chords, result.spacing_px, rtol=0, atol=1e-9)


def test_point_one_is_where_the_cable_leaves_the_marker():
    """Point 1 is within 0.5 px of where the true centreline crosses the marker disc's edge."""
    for family in ("U", "L"):
        _, result, frame = point_errors(Scene(family=family))
        assert np.linalg.norm(result.points_px[0] - frame.start_px) < 0.5
        assert np.linalg.norm(result.marker_centroid_px - frame.marker_center_px) < 0.5


def test_default_spacing_reaches_the_far_end():
    """Without a spacing, point N lands at the centreline's far end, all chords equal."""
    frame = render(Scene(family="U"))
    result = vfp.detect(frame.image, NUM_POINTS)
    chords = np.linalg.norm(np.diff(result.points_px, axis=0), axis=1)
    np.testing.assert_allclose(chords, result.spacing_px, rtol=0, atol=1e-6)
    np.testing.assert_allclose(result.points_px[-1], result.path_px[-1], atol=1e-3)
    # The skeleton stops short of the drawn end by about half the cable width.
    assert np.linalg.norm(result.points_px[-1] - frame.visible_px[-1]) < 7.0
    assert result.spacing_px <= result.path_length_px / (NUM_POINTS - 1)


def test_a_hook_at_the_far_end_is_replaced_by_the_line_before_it():
    """A path whose last pixel turns off the cable ends on the cable's line instead, as long
    as before (rendered frames: tests/perception/test_camera_loop.py)."""
    line = np.column_stack([np.linspace(10.0, 60.0, 51), np.linspace(20.0, 40.0, 51)])
    hooked = np.vstack([line, line[-1] + [[0.4, 0.9]]])
    straightened = vfp_path.straighten_end(hooked, vfp.VfpConfig())
    arc = lambda path: np.linalg.norm(np.diff(path, axis=0), axis=1).sum()  # noqa: E731
    assert arc(straightened) == pytest.approx(arc(hooked))
    direction = (line[-1] - line[0]) / np.linalg.norm(line[-1] - line[0])
    normal = np.array([-direction[1], direction[0]])
    np.testing.assert_allclose((straightened - line[0]) @ normal, 0.0, atol=1e-9)


@pytest.mark.parametrize("cable_share", [1.0, 0.57])
def test_the_cable_end_is_where_its_share_of_the_colour_halves(cable_share):
    """Along a line from the cable into the marker the end is found at the cable's end,
    0.1 px, both when the cable covers its pixels and when a blur wider than the cable leaves
    it 57 % of them, so that a cable lying on the marker looks marker-coloured (the frames of
    a 6 px streak across a 3.3 px cable)."""
    cable, marker, table = (
        np.array([25, 25, 25]),
        np.array([13, 13, 230]),
        np.array([204, 209, 209]),
    )
    row = np.zeros((1, 40, 3))
    u = np.arange(40)
    row[0, u < 14] = cable_share * cable + (1 - cable_share) * table  # on the table
    lying = (u >= 14) & (u < 20)  # on the marker, up to its end at u = 19.5
    row[0, lying] = cable_share * cable + (1 - cable_share) * marker
    row[0, u >= 20] = marker
    image = np.repeat(row, 3, axis=0).astype(np.uint8)
    end = vfp_path.cable_end(
        image, lambda t: np.column_stack([t, np.ones_like(t)]), 39, marker, table
    )
    assert end == pytest.approx(19.5, abs=0.1)


def test_first_forward_crossing_when_the_circle_meets_the_cable_several_times():
    """On a hairpin, where a mask circle crosses the cable again ahead, the first crossing wins."""
    frame = render(Scene(curve_m=hairpin()))
    spacing, count = 50.0, 8
    truth = frame.truth_points(count, spacing)
    # The circles about the first points leave the cable and meet it again on the way back.
    for point in truth[:3]:
        ahead = frame.visible_px[np.argmin(np.linalg.norm(frame.visible_px - point, axis=1)) :]
        signs = np.sign(np.linalg.norm(ahead - point, axis=1) - spacing)
        assert np.count_nonzero(np.diff(signs)) >= 2
    result = vfp.detect(frame.image, count, spacing)
    assert np.linalg.norm(result.points_px - truth, axis=1).max() < 1.0


@pytest.mark.parametrize(
    ("name", "changes", "mean_px", "max_px"),
    [
        ("noise sigma 10", {"noise_sigma": 10.0}, 0.5, 1.0),
        ("blur sigma 2.5 px", {"blur_sigma_px": 2.5}, 0.5, 1.0),
        ("blur sigma 5 px", {"blur_sigma_px": 5.0}, 1.0, 1.5),
        ("lighting gradient 45 %", {"gradient": 0.45}, 0.5, 1.0),
        ("distractors", {"distractors": True}, 0.5, 1.0),
        ("gap 6 px", {"gap_px": 6.0}, 0.5, 1.0),
        ("gap 12 px", {"gap_px": 12.0, "gap_at": 0.6}, 0.5, 1.0),
        ("spur 15 px", {"spur_px": 15.0}, 0.5, 1.0),
        ("everything", {"noise_sigma": 8.0, "blur_sigma_px": 1.5, "gradient": 0.3,
                        "distractors": True, "gap_px": 6.0}, 0.5, 1.0),
    ],
)  # fmt: skip
def test_robustness(name, changes, mean_px, max_px):
    """Noise, blur, uneven light, distractors, small gaps and spurs keep the points accurate."""
    errors, _, _ = point_errors(dataclasses.replace(Scene(family="U"), **changes))
    assert errors.mean() < mean_px, name
    assert errors.max() < max_px, name


@pytest.mark.parametrize("family", ["U", "S", "L", "M"])
@pytest.mark.parametrize("gap_px", [6.0, 12.0])
def test_gaps_are_bridged_and_distractors_left_out(family, gap_px):
    """A 12 px gap is jumped once (a 6 px one at most once: the table segmentation's closing
    may fill it), and no path point strays onto the distractors."""
    scene = Scene(family=family, gap_px=gap_px, distractors=True)
    errors, result, frame = point_errors(scene)
    assert result.gaps_bridged == 1 if gap_px > 10 else result.gaps_bridged <= 1
    assert errors.max() < 1.0
    distance_to_cable = np.min(
        np.linalg.norm(result.path_px[:, None, :] - frame.visible_px[None, :, :], axis=2), axis=1
    )
    # The path crosses the gap on a straight line: on a bend, up to about 3 px off the cable.
    assert distance_to_cable.max() < 3.5


@pytest.mark.parametrize("marker_bgr", [(40.0, 30.0, 215.0), (30.0, 40.0, 215.0)])
def test_red_marker_on_both_sides_of_hue_zero(marker_bgr):
    """Red just below hue 180 and just above hue 0 are both found (red wraps in OpenCV's HSV)."""
    hue = cv2.cvtColor(np.uint8([[marker_bgr]]), cv2.COLOR_BGR2HSV)[0, 0, 0]
    assert hue < 10 or hue > 170
    errors, _, _ = point_errors(Scene(family="L", marker_bgr=marker_bgr))
    assert errors.max() < 1.0


@pytest.mark.parametrize(
    "config",
    [
        vfp.VfpConfig(threshold_method="fixed"),
        vfp.VfpConfig(threshold_method="otsu"),
        vfp.VfpConfig(threshold_method="adaptive"),
        vfp.VfpConfig(edge_band_px=3),
        vfp.VfpConfig(thinning="zhang_suen"),
        vfp.VfpConfig(start_fit_quadratic=True, start_fit_length_px=35.0),
    ],
    ids=["fixed", "otsu", "adaptive", "edge band", "zhang-suen", "parabola start"],
)
def test_detector_options(config):
    """Other thresholds, the edge filter, Zhang-Suen thinning and a parabolic start fit work."""
    errors, _, _ = point_errors(Scene(family="M"), config=config)
    assert errors.mean() < 0.5
    assert errors.max() < 1.0


def test_light_cable_on_dark_table():
    """With dlo_polarity 'light' a white cable on a dark table is sampled as accurately."""
    scene = Scene(family="U", cable_bgr=(235.0, 235.0, 230.0), table_gray=70.0)
    errors, _, _ = point_errors(scene, config=vfp.VfpConfig(dlo_polarity="light"))
    assert errors.max() < 1.0


def test_no_marker_error():
    """A frame without the marker raises NoMarkerError carrying a full-size debug image."""
    frame = render(Scene(draw_marker=False))
    with pytest.raises(vfp.NoMarkerError, match="no marker") as caught:
        vfp.detect(frame.image, NUM_POINTS)
    assert isinstance(caught.value, vfp.VfpError)
    assert isinstance(caught.value, DloDrakeError) and not isinstance(caught.value, ValueError)
    assert caught.value.debug_image.shape == frame.image.shape
    assert caught.value.debug_image.dtype == np.uint8


def test_no_dlo_error_on_a_blank_table():
    """A marker on an empty table raises NoDloError with a debug image."""
    frame = render(Scene(draw_cable=False))
    with pytest.raises(vfp.NoDloError, match="no cable") as caught:
        vfp.detect(frame.image, NUM_POINTS)
    assert caught.value.debug_image.shape == frame.image.shape


def test_no_dlo_error_when_the_cable_is_away_from_the_marker():
    """A cable that does not start at the marker raises NoDloError naming the distance."""
    frame = render(Scene(family="U", marker_offset_px=(0.0, -70.0)))
    with pytest.raises(vfp.NoDloError, match="max_start_distance_px") as caught:
        vfp.detect(frame.image, NUM_POINTS)
    assert caught.value.debug_image.shape == frame.image.shape


def test_too_few_points_error():
    """Asking for more points than fit raises TooFewPointsError saying how many were found."""
    frame = render(Scene(family="U"))
    spacing = frame.nominal_spacing(NUM_POINTS)
    with pytest.raises(vfp.TooFewPointsError, match=r"only 10 of 15 points") as caught:
        vfp.detect(frame.image, 15, spacing)
    error = caught.value
    assert (error.num_found, error.num_points) == (10, 15)
    truth = frame.truth_points(NUM_POINTS, spacing)
    assert np.linalg.norm(error.points_px - truth, axis=1).max() < 1.0
    assert error.debug_image.shape == frame.image.shape


def test_odd_frames_raise_only_vfp_errors():
    """Black, white, all-red, noise and tiny-blob frames give a VfpError or a result, never an
    OpenCV exception."""
    rng = np.random.default_rng(0)
    frames = [
        np.zeros((120, 160, 3), np.uint8),
        np.full((120, 160, 3), 255, np.uint8),
        np.tile(np.uint8([30, 30, 220]), (120, 160, 1)),
        rng.integers(0, 256, (120, 160, 3), dtype=np.uint8),
    ]
    speck = np.full((120, 160, 3), 200, np.uint8)
    cv2.circle(speck, (40, 60), 8, (30, 30, 220), -1)
    cv2.line(speck, (50, 60), (53, 60), (40, 40, 40), 3)
    frames.append(speck)
    for image in frames:
        try:
            vfp.detect(image, 5)
        except vfp.VfpError as error:
            assert error.debug_image.shape == image.shape


def test_bad_arguments():
    """Bad counts and spacings raise ValueError naming the argument (a caller's bug), frames
    of the wrong format FrameFormatError, bad configs VfpConfigError naming the field."""
    image = render(Scene()).image
    with pytest.raises(ValueError, match="num_points"):
        vfp.detect(image, 1)
    with pytest.raises(ValueError, match="spacing_px"):
        vfp.detect(image, 5, -3.0)
    with pytest.raises(vfp.FrameFormatError, match="image_bgr"):
        vfp.detect(image[:, :, 0], 5)
    with pytest.raises(vfp.FrameFormatError, match="image_bgr"):
        vfp.detect(image.astype(np.float32), 5)
    with pytest.raises(vfp.VfpConfigError, match="threshold_method"):
        vfp.detect(image, 5, config=vfp.VfpConfig(threshold_method="magic"))
    with pytest.raises(vfp.VfpConfigError, match="marker_hsv_ranges"):
        vfp.detect(image, 5, config=vfp.VfpConfig(marker_hsv_ranges=[[0, 1, 2]]))
    with pytest.raises(vfp.VfpConfigError, match="marker_ambiguity_ratio"):
        vfp.detect(image, 5, config=vfp.VfpConfig(marker_ambiguity_ratio=0.0))
    with pytest.raises(vfp.VfpConfigError, match="min_frame_std"):
        vfp.detect(image, 5, config=vfp.VfpConfig(min_frame_std=-1.0))


def test_result_contents_and_debug_image():
    """The result orders the path from point 1, times every stage, and draws a debug image."""
    frame = render(Scene(family="S"))
    result = vfp.detect(frame.image, NUM_POINTS)
    np.testing.assert_array_equal(result.path_px[0], result.points_px[0])
    steps = np.linalg.norm(np.diff(result.path_px, axis=0), axis=1)
    assert steps.max() < 3.0
    assert result.path_length_px == pytest.approx(steps.sum())
    stages = {"marker", "segmentation", "thinning", "path", "sampling", "total"}
    assert set(result.timings) == stages
    assert result.timings["total"] >= sum(v for k, v in result.timings.items() if k != "total")
    assert result.marker_mask.shape == result.dlo_mask.shape == frame.image.shape[:2]
    picture = vfp.debug_image(frame.image, result)
    assert picture.shape == frame.image.shape and picture.dtype == np.uint8
    assert np.count_nonzero(np.any(picture != frame.image, axis=2)) > 1000


def test_vfp_command_writes_json_with_metres(tmp_path):
    """vfp_command writes N x 2 (u, v) points, metres through the calibration, and a picture."""
    frame = render(Scene(family="U"))
    image_path = tmp_path / "frame.png"
    cv2.imwrite(str(image_path), frame.image)
    calibration_path = tmp_path / "calibration.yaml"
    frame.calibration.save(calibration_path)
    spacing = frame.nominal_spacing(NUM_POINTS)
    output = vfp.vfp_command(
        image_path,
        NUM_POINTS,
        spacing_px=spacing,
        calibration_path=calibration_path,
        json_out=tmp_path / "points.json",
        debug_out=tmp_path / "debug.png",
    )
    assert json.loads((tmp_path / "points.json").read_text()) == output
    assert np.shape(output["points_px"]) == (NUM_POINTS, 2)
    assert output["spacing_px"] == pytest.approx(spacing)
    assert "total" in output["timings"]
    truth_m = frame.calibration.to_metres(frame.truth_points(NUM_POINTS, spacing))
    assert np.linalg.norm(np.array(output["points_m"]) - truth_m, axis=1).max() < 1e-3
    assert cv2.imread(str(tmp_path / "debug.png")).shape == frame.image.shape


def test_vfp_command_user_errors(tmp_path):
    """A missing or unreadable image is a VfpInputError (a ValueError) naming the file."""
    with pytest.raises(vfp.VfpInputError, match="no such image file"):
        vfp.vfp_command(tmp_path / "missing.png", NUM_POINTS)
    junk = tmp_path / "junk.png"
    junk.write_text("not an image")
    with pytest.raises(vfp.VfpInputError, match="junk.png: cannot read the file as an image"):
        vfp.vfp_command(junk, NUM_POINTS)


def test_vfp_command_writes_the_debug_image_on_failure(tmp_path):
    """On a detection failure vfp_command still writes the error's debug image, then raises."""
    image_path = tmp_path / "blank.png"
    cv2.imwrite(str(image_path), render(Scene(draw_marker=False)).image)
    with pytest.raises(vfp.NoMarkerError):
        vfp.vfp_command(image_path, NUM_POINTS, debug_out=tmp_path / "debug.png")
    assert (tmp_path / "debug.png").is_file()


def test_calibration_gives_the_spacing_in_pixels():
    """spacing_px from the calibration for l_s = L / (N - 1) matches the drawn chord to 2 %."""
    scene = Scene(family="M")
    frame = render(scene)
    calibration: PlaneCalibration = frame.calibration
    segment = scene.length_m / (NUM_POINTS - 1)
    spacing = calibration.spacing_px(segment, near_point_m=frame.curve_m.mean(axis=0))
    truth_m = frame.calibration.to_metres(frame.truth_points(NUM_POINTS - 1, spacing))
    chords_m = np.linalg.norm(np.diff(truth_m, axis=0), axis=1)
    np.testing.assert_allclose(chords_m, segment, rtol=0.02)


def test_empty_frame_is_no_frame_error():
    """An empty image (no frame arrived) raises NoFrameError, with no debug image."""
    for shape in ((0, 0, 3), (0, 0, 4), (0, 640, 3)):
        with pytest.raises(vfp.NoFrameError, match="no frame") as caught:
            vfp.detect(np.zeros(shape, np.uint8), NUM_POINTS)
        assert caught.value.debug_image is None


@pytest.mark.parametrize(
    "make",
    [
        lambda image: image.astype(np.float32) / 255,
        lambda image: image.astype(np.uint16) * 257,
        lambda image: image[:, :, 0],
        lambda image: image[:, :, :2].copy(),
        lambda image: image[:8, :8],
        lambda image: image.tolist(),
    ],
    ids=["float32", "uint16", "grey", "two channels", "8x8", "list"],
)
def test_wrong_frame_format_is_frame_format_error(make):
    """A frame of the wrong dtype, channel count, size or type raises FrameFormatError (a
    VfpError) naming image_bgr."""
    with pytest.raises(vfp.FrameFormatError, match="image_bgr"):
        vfp.detect(make(render(Scene()).image), NUM_POINTS)


@pytest.mark.parametrize("bgr", [(0, 0, 0), (255, 255, 255), (128, 128, 128), (30, 30, 220)])
def test_uniform_frames_are_blank(bgr):
    """All-black, all-white, grey and all-red frames raise BlankFrameError with a debug image."""
    image = np.tile(np.uint8(bgr), (120, 160, 1))
    with pytest.raises(vfp.BlankFrameError, match="blank frame") as caught:
        vfp.detect(image, 5)
    assert caught.value.debug_image.shape == image.shape


def _with_red_disc(frame, radius_px: float, clearance_px: float = 60.0) -> np.ndarray:
    """The frame with a red disc of `radius_px` at least `clearance_px` from the cable."""
    image = frame.image.copy()
    height, width = image.shape[:2]
    us, vs = np.meshgrid(np.arange(40, width - 40, 4), np.arange(40, height - 40, 4))
    spots = np.column_stack([us.ravel(), vs.ravel()])
    distance = np.min(np.linalg.norm(spots[:, None] - frame.curve_px[None, ::10], axis=2), axis=1)
    centre = spots[np.argmax(distance >= clearance_px)]
    cv2.circle(image, tuple(int(c) for c in centre), int(radius_px), (40, 30, 215), -1)
    return image


def test_two_comparable_markers_are_ambiguous():
    """A second red disc of 0.9 x the marker's radius raises AmbiguousMarkerError with both
    blobs' areas; with marker_ambiguity_ratio above their ratio the largest (the marker) wins."""
    scene = Scene(family="U")
    frame = render(scene)
    image = _with_red_disc(frame, 0.9 * scene.marker_radius_px)
    spacing = frame.nominal_spacing(NUM_POINTS)
    with pytest.raises(vfp.AmbiguousMarkerError, match="ambiguous marker") as caught:
        vfp.detect(image, NUM_POINTS, spacing)
    large, small = caught.value.areas_px
    assert 0.6 < small / large < 0.9  # (10 px / 12 px)^2 plus anti-aliasing
    assert np.linalg.norm(caught.value.centroids_px[0] - frame.marker_center_px) < 0.5
    result = vfp.detect(image, NUM_POINTS, spacing, vfp.VfpConfig(marker_ambiguity_ratio=0.95))
    truth = frame.truth_points(NUM_POINTS, spacing)
    assert np.linalg.norm(result.points_px - truth, axis=1).max() < 1.0


def test_a_small_red_speck_is_not_ambiguous():
    """A red disc of 0.6 x the marker's radius (area ratio 0.36 < 0.5) is left out."""
    scene = Scene(family="S")
    frame = render(scene)
    spacing = frame.nominal_spacing(NUM_POINTS)
    result = vfp.detect(_with_red_disc(frame, 0.6 * scene.marker_radius_px), NUM_POINTS, spacing)
    truth = frame.truth_points(NUM_POINTS, spacing)
    assert np.linalg.norm(result.points_px - truth, axis=1).max() < 1.0


def test_a_hidden_stretch_longer_than_the_bridge_is_too_few_points():
    """A 40 px gap (over gap_bridge_px = 25) ends the centreline: TooFewPointsError, never
    points spread over the visible part."""
    frame = render(Scene(family="U", gap_px=40.0))
    with pytest.raises(vfp.TooFewPointsError):
        vfp.detect(frame.image, NUM_POINTS, frame.nominal_spacing(NUM_POINTS))


def test_the_skeleton_graph_both_ways_finds_what_the_undirected_routines_find():
    """The skeleton graph stored both ways: scipy's directed Dijkstra on it gives the
    distances, predecessors and sources (ties included) of its undirected one on
    coo_matrix(...).tocsr() of the edges given once, and the same connected components,
    with int32 columns (the skeleton's neighbours) and int64 (bridges' ends appended)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components, dijkstra

    rng = np.random.default_rng(5)
    count = 300
    for _ in range(5):
        pairs = np.unique(rng.integers(0, count, (rng.integers(150, 600), 2)), axis=0)
        pairs = pairs[pairs[:, 0] != pairs[:, 1]]  # No loops: a skeleton has none.
        pairs = pairs[rng.permutation(len(pairs))]
        # Lengths of a pixel grid's: many equal path lengths, so many ties.
        weights = rng.choice([1.0, np.sqrt(2.0), 2.0], len(pairs))
        for cols in (pairs[:, 1].astype(np.int32), pairs[:, 1]):
            graph = vfp_path._graph(pairs[:, 0], cols, weights, count)
            given = coo_matrix((weights, (pairs[:, 0], cols)), shape=(count, count)).tocsr()
            assert np.array_equal(
                connected_components(graph, directed=False)[1],
                connected_components(given, directed=False)[1],
            )
            for start in range(0, count, 23):
                got = dijkstra(graph, indices=start, return_predecessors=True)
                want = dijkstra(given, directed=False, indices=start, return_predecessors=True)
                assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True))
            sources = rng.choice(count, 40, replace=False)
            got = dijkstra(graph, indices=sources, min_only=True, return_predecessors=True)
            want = dijkstra(
                given, directed=False, indices=sources, min_only=True, return_predecessors=True
            )
            assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True))


def plain_skeleton_edges(pixels):
    """`vfp_path._skeleton_edges` as first written: a node index over the skeleton's box."""
    us, vs = (pixels - (pixels.min(axis=0) - 1)).T
    width = int(us.max()) + 2
    at = vs * width + us
    occupied = np.zeros((int(vs.max()) + 2) * width, bool)
    occupied[at] = True
    index = np.full(occupied.shape, -1, np.int32)
    index[at] = np.arange(len(pixels))
    rows, cols, weights = [], [], []
    for dv, du in vfp_path._HALF_NEIGHBOURS:
        neighbour = index[at + (dv * width + du)]
        ok = neighbour >= 0
        rows.append(np.flatnonzero(ok))
        cols.append(neighbour[ok])
        weights.append(np.full(ok.sum(), np.hypot(dv, du)))
    ring = [occupied[at + (dv * width + du)] for dv, du in vfp_path._RING]
    runs = sum((ring[k] & ~ring[k - 1]).astype(np.uint8) for k in range(len(ring)))
    ends = np.flatnonzero(runs <= 1)
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(weights), ends


def test_skeleton_edges_are_the_node_index_s():
    """The edges (in the same order) and the ends by bisection in the sorted positions, as by
    a node index over the box: thinned random blobs (pieces in any order), scattered pixels,
    a clump, one pixel, pixels on the frame's first rows and columns."""
    rng = np.random.default_rng(11)
    sets = [np.array([[0, 0]]), np.array([[5, 7], [6, 8], [7, 8], [0, 0], [1, 1]])]
    for _ in range(6):
        mask = cv2.GaussianBlur(rng.random((120, 160)), (0, 0), 4.0) > 0.5
        vs, us = np.nonzero(cv2.ximgproc.thinning(mask.astype(np.uint8) * 255))
        pixels = np.column_stack([us, vs])
        sets += [pixels, pixels[rng.permutation(len(pixels))]]
    sets.append(np.unique(rng.integers(0, 30, (400, 2)), axis=0))
    sets.append(np.column_stack(np.nonzero(np.ones((4, 5))))[:, ::-1])
    for pixels in sets:
        for got, want in zip(
            vfp_path._skeleton_edges(pixels), plain_skeleton_edges(pixels), strict=True
        ):
            np.testing.assert_array_equal(got, want)


def test_nearest_distances_are_ckdtree_s():
    """The start's distances to the marker contour: cKDTree's exactly, on pixel (integer)
    points and contours as the VFP's and on fractional ones."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(6)
    for scale in (1, 0.37):
        points = rng.integers(0, 200, (500, 2)) * scale
        contour = rng.integers(50, 150, (80, 2)) * scale
        expected = cKDTree(contour).query(points)[0]
        assert np.array_equal(vfp_path._nearest_distances(points, contour), expected)


@pytest.mark.parametrize("half_width", [1.0, 2.0, 4.0])
def test_smoothing_is_the_shrinking_window_mean(half_width):
    """The moving average: the same values as the per-point window of half width
    min(i, M - 1 - i, h) (gathered from the cumulative sums), short paths included."""
    rng = np.random.default_rng(7)
    for count in (3, 4, 5, 8, 9, 300):
        path = np.cumsum(rng.normal(0.0, 1.0, (count, 2)), axis=0)
        cumulative = np.vstack([np.zeros((1, 2)), np.cumsum(path, axis=0)])
        i = np.arange(count)
        half = np.minimum(np.minimum(i, count - 1 - i), int(half_width))
        expected = (cumulative[i + half + 1] - cumulative[i - half]) / (2 * half + 1)[:, None]
        assert np.array_equal(vfp_path._smooth(path, half_width), expected)


def test_longest_run_is_the_loop_s():
    """The widening's longest run: a walk over the flags' values exactly, runs at the ends
    and single points included."""
    from dlo_drake.perception import vfp_doubts

    def walked(flags, arc):
        best, start = 0.0, None
        for k, flag in enumerate(flags):
            if flag and start is None:
                start = k
            if start is not None and (not flag or k == len(flags) - 1):
                best = max(best, float(arc[(k if flag else k - 1)] - arc[start]))
                start = None
        return best

    rng = np.random.default_rng(8)
    for count, share in ((300, 0.5), (300, 0.9), (50, 0.05), (1, 1.0), (4, 0.0)):
        arc = np.cumsum(rng.uniform(0.5, 1.5, count))
        for _ in range(20):
            flags = rng.random(count) < share
            assert vfp_doubts._longest_run(flags, arc) == walked(flags, arc)


def test_median_is_numpys():
    """The median width: np.median's value exactly, odd and even counts, ties included."""
    from dlo_drake.perception import vfp_doubts

    rng = np.random.default_rng(9)
    for count in (1, 2, 3, 11, 12, 300, 301):
        for dtype in (np.float32, np.float64):
            for _ in range(20):
                values = (rng.integers(1, 30, count) * rng.uniform(0.5, 1.5)).astype(dtype)
                assert vfp_doubts._median(values) == float(np.median(values))


def test_longest_branch_counts_as_the_masks_did():
    """The longest branch: the distances of the reached nodes whose source is a path node
    outside the ends, as masked over finite distances and sources, several pieces."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    from dlo_drake.perception import vfp_doubts

    rng = np.random.default_rng(10)
    for count in (5, 40, 300):
        for _ in range(20):
            rows = rng.integers(0, count, 2 * count)
            cols = (rows + rng.integers(1, 4, 2 * count)) % count
            keep = rng.random(2 * count) < 0.6
            lengths = rng.choice([1.0, np.sqrt(2.0), 7.5], 2 * count)[keep]
            rows, cols = rows[keep], cols[keep]
            graph = csr_matrix(
                (np.concatenate([lengths, lengths]), (np.r_[rows, cols], np.r_[cols, rows])),
                shape=(count, count),
            )
            order = rng.permutation(count)[: rng.integers(1, count + 1)]
            ends = rng.random(len(order)) < 0.3
            distance, _, sources = dijkstra(
                graph, indices=order, min_only=True, return_predecessors=True
            )
            in_tail = np.zeros(count, bool)
            in_tail[order[ends]] = True
            counted = np.isfinite(distance) & (sources >= 0)
            counted[counted] = ~in_tail[sources[counted]]
            expected = float(distance[counted].max()) if counted.any() else 0.0
            assert vfp_doubts._longest_branch(graph, order, ends) == expected


def test_mask_half_widths_are_the_padded_box_s():
    """The half widths: those of the distance transform of the path's box grown by 40 px
    and padded by np.pad, at rounded and clipped points, off the frame included."""
    from dlo_drake.perception.vfp_widths import mask_half_widths

    def padded(dlo_mask, path):
        pixels = np.rint(path).astype(int)
        height, width = dlo_mask.shape
        u0, v0 = np.maximum(pixels.min(axis=0) - 40, 0)
        u1, v1 = np.minimum(pixels.max(axis=0) + 41, (width, height))
        box = np.pad(dlo_mask[v0:v1, u0:u1], 1)
        distance = cv2.distanceTransform(box, cv2.DIST_L2, 3)
        u = np.clip(pixels[:, 0] - u0 + 1, 0, box.shape[1] - 1)
        v = np.clip(pixels[:, 1] - v0 + 1, 0, box.shape[0] - 1)
        return distance[v, u]

    rng = np.random.default_rng(11)
    for _ in range(30):
        dlo_mask = cv2.dilate((rng.random((120, 160)) < 0.02).astype(np.uint8) * 255, None)
        for path in (
            rng.integers(0, (160, 120), (50, 2)),
            rng.uniform(0, 119, (50, 2)),
            rng.integers(-90, 250, (50, 2)),
            rng.uniform(-90.0, 250.0, (3, 2)),
        ):
            expected = padded(dlo_mask, path)
            widths = mask_half_widths(dlo_mask, path)
            assert widths.dtype == expected.dtype and np.array_equal(widths, expected)
