"""The VFP's default segmentation (the cable is what differs from the table) and its doubts,
on frames the tests render (`dlo_drake.testing`): each kind of cable and table, lighting and
clutter, and each doubtful centreline raising its error instead of returning points."""

import cv2
import numpy as np
import pytest

from dlo_drake.perception import vfp, vfp_segmentation
from dlo_drake.testing import Scene, render

NUM_POINTS = 10


def point_errors(scene: Scene, config=None):
    """(per-point pixel errors against the truth, the result) at the nominal spacing."""
    frame = render(scene)
    spacing = frame.nominal_spacing(NUM_POINTS)
    result = vfp.detect(frame.image, NUM_POINTS, spacing, config)
    return np.linalg.norm(
        result.points_px - frame.truth_points(NUM_POINTS, spacing), axis=1
    ), result


BLUE_MARKER = {"marker_bgr": (200.0, 60.0, 20.0)}
BLUE_RANGES = [[100, 120, 80, 130, 255, 255]]


@pytest.mark.parametrize(
    ("name", "changes", "config"),
    [
        ("dark cable, light table", {}, {}),
        ("blue cable, light table", {"cable_bgr": (170.0, 80.0, 30.0)}, {}),
        ("yellow cable, light table", {"cable_bgr": (40.0, 190.0, 200.0), "table_gray": 235.0}, {}),
        ("orange cable, light table", {"cable_bgr": (40.0, 120.0, 240.0), **BLUE_MARKER},
         {"marker_hsv_ranges": BLUE_RANGES}),
        ("light cable, light table", {"cable_bgr": (245.0, 245.0, 240.0), "table_gray": 170.0},
         {}),
        ("light cable, dark table", {"cable_bgr": (235.0, 235.0, 230.0), "table_gray": 60.0}, {}),
        ("uneven light", {"gradient": 0.45, "cable_bgr": (170.0, 80.0, 30.0)}, {}),
        ("a shadow across", {"shadow": 0.4}, {}),
        ("the table's dark edge", {"table_edge_px": 80.0}, {}),
        ("other objects", {"distractors": True, "cable_bgr": (40.0, 190.0, 200.0)}, {}),
    ],
)  # fmt: skip
def test_table_segmentation_without_tuning(name, changes, config):
    """With the default settings (no polarity, no threshold), every kind of cable on every
    kind of table, under uneven light, a shadow, by the table's edge and among other objects,
    is sampled to within a pixel."""
    scene = Scene(**{"family": "U", **changes})
    errors, _result = point_errors(scene, vfp.VfpConfig(**config))
    assert errors.mean() < 0.5, name
    assert errors.max() < 1.0, name


def test_the_table_estimate_keeps_the_table_and_drops_the_cable():
    """The median table estimate is the table's colour under a thin cable and follows a large
    region (the table's edge) instead of flagging it as cable."""
    frame = render(Scene(family="U", table_edge_px=40.0, cable_bgr=(170.0, 80.0, 30.0)))
    table = vfp_segmentation.table_estimate(frame.image, 41)
    u, v = np.rint(frame.visible_px[len(frame.visible_px) // 2]).astype(int)
    assert np.abs(table[v, u].astype(float) - 210.0).max() < 6.0
    assert np.abs(table[470, 320].astype(float) - 50.0).max() < 6.0
    contrast = vfp_segmentation.table_contrast(frame.image, table, vfp.VfpConfig())
    assert contrast[v, u] > 0.5
    assert contrast[470, 320] < 0.05 and contrast[100, 600] < 0.05


def test_grey_methods_stay_available():
    """The grey-level "background" method (a dark cable) and the paper's edge-band filter are
    still options."""
    for config in (vfp.VfpConfig(threshold_method="background"), vfp.VfpConfig(edge_band_px=3)):
        errors, _ = point_errors(Scene(family="S"), config)
        assert errors.max() < 1.0


def test_a_given_mask_replaces_the_segmentation():
    """With `dlo_mask`, a cable the segmentation cannot see (table-coloured) is sampled from
    the mask: the marker and the path work as before."""
    scene = Scene(family="U", cable_bgr=(212.0, 210.0, 208.0))
    frame = render(scene)
    spacing = frame.nominal_spacing(NUM_POINTS)
    with pytest.raises(vfp.VfpError):
        vfp.detect(frame.image, NUM_POINTS, spacing)
    mask = np.zeros(frame.image.shape[:2], np.uint8)
    curve = np.round(frame.curve_px * 16).astype(np.int32)
    cv2.polylines(mask, [curve], False, 255, 7, cv2.LINE_8, shift=4)
    result = vfp.detect(frame.image, NUM_POINTS, spacing, dlo_mask=mask)
    errors = np.linalg.norm(result.points_px - frame.truth_points(NUM_POINTS, spacing), axis=1)
    assert errors.max() < 1.5
    with pytest.raises(ValueError, match="dlo_mask must be an"):
        vfp.detect(frame.image, NUM_POINTS, spacing, dlo_mask=mask[:-1])


def test_a_second_cable_touching_is_a_touching_object_error():
    """A second cable lying across the middle of the first: TouchingObjectError, no points."""
    frame = render(Scene(family="U"))
    image = frame.image.copy()
    middle = frame.visible_px[len(frame.visible_px) // 2]
    offset = np.array((80, 80))
    cv2.line(image, tuple(np.int32(middle - offset)), tuple(np.int32(middle + offset)),
             (40, 40, 45), 7, cv2.LINE_AA)  # fmt: skip
    with pytest.raises(vfp.TouchingObjectError, match="branch leaves the centreline") as caught:
        vfp.detect(image, NUM_POINTS)
    assert isinstance(caught.value, vfp.DoubtfulCentrelineError)
    assert caught.value.debug_image.shape == image.shape


def test_a_path_running_onto_a_large_object_is_a_leaves_cable_error():
    """A dark slab the cable runs into mid-way (the table's edge, a box): the mask widens along
    the path, LeavesCableError."""
    frame = render(Scene(family="I", rotation_deg=0.0, length_m=0.5))
    image = frame.image.copy()
    k = int(0.55 * len(frame.visible_px))
    point = frame.visible_px[k]
    tangent = frame.visible_px[k + 5] - frame.visible_px[k - 5]
    tangent /= np.linalg.norm(tangent)
    normal = np.array([-tangent[1], tangent[0]])
    # A slab 20 px wide along the cable over 40 px, then the cable goes on; the mask is every
    # dark pixel (the doubt is about the mask, whichever segmenter made it).
    corners = [
        point + a * tangent + b * normal for a, b in ((0, -10), (40, -10), (40, 10), (0, 10))
    ]
    cv2.fillPoly(image, [np.int32(corners)], (45, 40, 40))
    dark = np.where(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) < 128, 255, 0).astype(np.uint8)
    with pytest.raises(vfp.LeavesCableError, match="widens"):
        vfp.detect(image, NUM_POINTS, dlo_mask=dark)


def test_a_jump_onto_another_colour_is_a_centreline_jump_error():
    """A gap mid-way bridged onto a piece of another colour: CentrelineJumpError."""
    frame = render(Scene(family="I", length_m=0.5, gap_px=12.0, gap_at=0.5))
    image = frame.image.copy()
    arc = np.concatenate(
        [[0.0], np.cumsum(np.linalg.norm(np.diff(frame.visible_px, axis=0), axis=1))]
    )
    beyond = frame.visible_px[arc > 0.5 * arc[-1] + 8.0]
    cv2.polylines(image, [np.int32(beyond)], False, (30, 200, 230), 7, cv2.LINE_AA)
    with pytest.raises(vfp.CentrelineJumpError, match="jumps a"):
        vfp.detect(image, NUM_POINTS)


def test_too_short_a_centreline_for_free_spacing_is_too_few_points():
    """With the spacing free, a stub shorter than (N - 1) min_spacing_px is no cable."""
    frame = render(Scene(family="U"))
    with pytest.raises(vfp.TooFewPointsError):
        vfp.detect(frame.image, 10, None, vfp.VfpConfig(min_spacing_px=200.0))


def test_a_far_end_object_is_cut_off():
    """An object of another colour and width at the cable's far end (a ferrule, a connector)
    is not cable: point N stays at the cable's end."""
    frame = render(Scene(family="U"))
    image = frame.image.copy()
    end, before = frame.visible_px[-1], frame.visible_px[-12]
    along = (end - before) / np.linalg.norm(end - before)
    across = np.array([-along[1], along[0]])
    # A grey block 11 px wide and 20 px long from the cable's end on.
    corners = [
        end + a * along + b * across for a, b in ((0, -5.5), (20, -5.5), (20, 5.5), (0, 5.5))
    ]
    cv2.fillPoly(image, [np.round(np.array(corners) * 16).astype(np.int32)], (120, 120, 120),
                 cv2.LINE_AA, shift=4)  # fmt: skip
    result = vfp.detect(image, NUM_POINTS)
    assert np.linalg.norm(result.points_px[-1] - end) < 2.5
    kept = vfp.detect(image, NUM_POINTS, None, vfp.VfpConfig(cut_at_cable_end=False))
    assert np.linalg.norm(kept.points_px[-1] - end) > 10.0


def test_two_cables_leaving_the_marker_are_an_ambiguous_start():
    """A second cable leaving the marked tool beside the first: AmbiguousStartError."""
    frame = render(Scene(family="U"))
    image = frame.image.copy()
    centre = frame.marker_center_px
    away = centre - frame.visible_px[20]
    away /= np.linalg.norm(away)
    start, end = centre + 12.0 * away, centre + 160.0 * away
    cv2.line(image, tuple(np.int32(start)), tuple(np.int32(end)), (45, 40, 40), 7, cv2.LINE_AA)
    with pytest.raises(vfp.AmbiguousStartError, match="two pieces"):
        vfp.detect(image, NUM_POINTS)


@pytest.mark.parametrize("strip_px", [10.0, 14.0])
@pytest.mark.parametrize("cable_bgr", [(45.0, 40.0, 40.0), (130.0, 120.0, 115.0)])
def test_a_strip_of_table_between_the_cable_and_the_tables_edge_is_table(strip_px, cable_bgr):
    """A cable running parallel to the table's dark edge, a narrow strip of table between
    them: the centred table estimate mixes the edge in there, but the strip is the table seen
    from beside it, so no branch into it (TouchingObjectError) and the points are the
    cable's. A grey cable, of about the colour of the mix across the edge below it, is not
    the table seen from there (the table beside must be the same further on): the whole
    cable is kept, point N at its end."""
    bottom = render(Scene(family="U")).visible_px[:, 1].max()
    edge_px = 480.0 - (bottom + 3.5 + strip_px)
    frame = render(Scene(family="U", table_edge_px=edge_px, cable_bgr=cable_bgr))
    result = vfp.detect(frame.image, NUM_POINTS)
    errors = np.linalg.norm(result.points_px - frame.truth_points(NUM_POINTS, result.spacing_px),
                            axis=1)  # fmt: skip
    assert errors.max() < 1.0
    assert np.linalg.norm(result.points_px[-1] - frame.visible_px[-1]) < 1.5


def seen_from_beside_reference(image, config):
    """`weak` after the table seen from beside, read from its definition (docs/method.md 9.1)
    whole-frame in float64: each direction's shifted estimates as slices of the padded
    estimate, the coarse probe of every 8th pixel grown by one step, then each weak pixel
    there dropped when its own contrast or that against an asked direction is under the low
    threshold."""
    height, width = image.shape[:2]
    table = vfp_segmentation.table_estimate(image, config.background_kernel_px)
    contrast = vfp_segmentation.table_contrast(image, table, config)
    weak = contrast >= config.table_contrast_low
    shift = config.background_kernel_px // 2
    pad = 2 * shift
    padded = cv2.copyMakeBorder(table, pad, pad, pad, pad, cv2.BORDER_REPLICATE).astype(float)
    smooth = cv2.GaussianBlur(image, (5, 5), 0).astype(float)
    prevailing = np.median(table[::8, ::8].reshape(-1, 3), axis=0)

    def at(k, du, dv):
        top, left = pad + k * shift * dv, pad + k * shift * du
        return padded[top : top + height, left : left + width]

    def squared(colours, seen):
        return ((colours - seen) ** 2).sum(axis=-1) / (seen.mean(axis=-1) + 20.0) ** 2

    edge, low = vfp_segmentation.TABLE_EDGE_CONTRAST**2, config.table_contrast_low**2
    asked_any = np.zeros((height, width), bool)
    beside = contrast.astype(float) ** 2 < low
    for du, dv in vfp_segmentation._DIRECTIONS:
        seen = at(1, du, dv)
        asked = (squared(at(0, 0, 0), seen) >= edge) & (squared(at(2, du, dv), seen) < edge)
        asked &= squared(prevailing, seen) < low
        asked_any |= asked
        beside |= asked & (squared(smooth, seen) < low)
    probe = cv2.dilate(asked_any[::8, ::8].astype(np.uint8), np.ones((3, 3)))
    near = cv2.resize(probe, (width, height), interpolation=cv2.INTER_NEAREST) > 0
    return weak & ~(near & beside)


@pytest.mark.parametrize(
    ("strip_px", "changes"),
    [
        (10.0, {}),
        (14.0, {"cable_bgr": (130.0, 120.0, 115.0)}),
        (10.0, {"noise_sigma": 5.0, "gradient": 0.45}),
        (None, {}),
    ],
)
def test_the_table_seen_from_beside_is_its_definition(strip_px, changes):
    """The vectorised step (the 8 directions at once, only the weak pixels near a table edge
    examined, a plain table skipped) drops exactly the pixels its definition drops: by a
    strip of table between the cable and the table's edge, and on a plain table (none)."""
    config = vfp.VfpConfig()
    if strip_px is not None:
        bottom = render(Scene(family="U")).visible_px[:, 1].max()
        changes = {**changes, "table_edge_px": 480.0 - (bottom + 3.5 + strip_px)}
    image = render(Scene(family="U", **changes)).image
    table = vfp_segmentation.table_estimate(image, config.background_kernel_px)
    contrast = vfp_segmentation.table_contrast(image, table, config)
    weak = cv2.compare(contrast, config.table_contrast_low, cv2.CMP_GE)
    before = np.count_nonzero(weak)
    smooth = cv2.GaussianBlur(image, (5, 5), 0)
    vfp_segmentation._table_seen_around(contrast, weak, smooth, table, config)
    np.testing.assert_array_equal(weak > 0, seen_from_beside_reference(image, config))
    assert (np.count_nonzero(weak) < before) == (strip_px is not None)


def test_a_plain_table_is_one_no_direction_would_ask():
    """`_plain` skips the directions only where none is asked: of two levels (all channels at
    one of them) it says plain exactly when `_edge` finds no edge between them."""
    for low in range(0, 256, 5):
        for spread in range(0, 40):
            high = low + spread
            if high > 255:
                break
            table = np.array([[[low] * 3, [high] * 3]], np.uint8)
            darker = np.full((3, 1), low, np.float32)
            lighter = np.full((3, 1), high, np.float32)
            edge = vfp_segmentation._edge(lighter, darker)[0]
            if vfp_segmentation._plain(table):
                assert not edge, (low, high)
            else:
                # The 1 % margin: never far from an edge.
                assert 3 * spread**2 >= 0.98 * 0.05**2 * (low + 20) ** 2, (low, high)


@pytest.mark.parametrize("low", [0.05, 0.15, 0.3])
def test_only_a_colour_near_the_prevailing_table_can_match_an_estimate_that_has_it(low):
    """`_near_prevailing` is a necessary condition, and a tight one: the farthest colour c
    that matches an estimate s matching the prevailing p (both by `_squared_contrast`, over
    s's brightness) lies along grey from p, s lighter than p and c lighter than s (a lighter
    s allows more); it is near, and within 2 % of the bound's reach."""
    for level in range(40, 181, 20):
        prevailing = np.full(3, level, np.float32)

        def greys(values):
            return np.tile(np.asarray(values, np.float32), (3, 1))

        def matching(colours, estimates):
            return vfp_segmentation._squared_contrast(greys(colours), greys(estimates)) < low**2

        steps = np.arange(0.0, 120.0, 0.01, dtype=np.float32)  # Finer than the levels.
        estimate = (level + steps)[matching(level, level + steps)].max()
        colour = (estimate + steps)[matching(estimate + steps, estimate)].max()
        near = vfp_segmentation._near_prevailing(
            np.array([[colour], [colour], [colour]], np.float32), prevailing, low
        )
        assert near[0], (level, estimate, colour)
        reach = 2 * low * (level + 20) / (1 - low / np.sqrt(3))
        assert np.sqrt(3) * (colour - level) >= 0.98 * reach, (level, colour)
    black = np.zeros((3, 1), np.float32)
    assert not vfp_segmentation._near_prevailing(black, np.full(3, 210, np.float32), low)[0]


def test_the_median_colour_is_numpys():
    """`_median_colour` (one partition) is np.median per channel in float32, for odd and
    even counts (the mean of the two middle levels, a half level), one pixel, a constant
    image and the strided grid of a table."""
    rng = np.random.default_rng(13)
    images = [rng.integers(0, 256, shape, dtype=np.uint8) for shape in [(60, 80, 3), (7, 9, 3)]]
    images += [rng.integers(100, 103, (2, 3, 3), dtype=np.uint8), np.full((1, 1, 3), 7, np.uint8)]
    images.append(np.full((4, 4, 3), 255, np.uint8))
    images.append(np.array([[[10, 0, 255], [11, 255, 255]]], np.uint8))
    images.append(rng.integers(0, 256, (481, 647, 3), dtype=np.uint8)[::8, ::8])
    for image in images:
        expected = np.median(image.reshape(-1, 3), axis=0).astype(np.float32)
        median = vfp_segmentation._median_colour(image)
        assert median.dtype == np.float32
        np.testing.assert_array_equal(median, expected)
    np.testing.assert_array_equal(vfp_segmentation._median_colour(images[5]), [10.5, 127.5, 255])


def test_the_in_place_squared_contrast_is_the_formulas():
    """`_squared_contrast` (in place, a channel at a time) is the formula's float32 value to
    the bit, |c - s|^2 / ((s_0 + s_1 + s_2) / 3 + 20)^2, for each broadcast its callers use
    (a colour against 8 directions' estimates, the prevailing half-level colour against
    estimates, estimates against estimates), and `_near_prevailing` is the formula's ball."""
    rng = np.random.default_rng(17)

    def levels(*shape):
        return rng.integers(0, 256, shape).astype(np.float32)

    def formula(colours, table):
        difference = colours - table
        squared = difference[0] * difference[0]
        squared += difference[1] * difference[1]
        squared += difference[2] * difference[2]
        brightness = (table[0] + table[1] + table[2]) / 3.0 + 20.0
        return squared / (brightness * brightness)

    prevailing = np.array([210.5, 3.0, 127.5], np.float32)
    cases = [
        (levels(3, 1, 900), levels(3, 8, 900)),
        (prevailing[:, None], levels(3, 900)),
        (levels(3, 900), levels(3, 900)),
        (levels(3, 1, 40), levels(3, 8, 40)),
        (np.zeros((3, 5), np.float32), np.full((3, 5), 255, np.float32)),
    ]
    for colours, table in cases:
        expected = formula(colours, table)
        squared = vfp_segmentation._squared_contrast(colours, table)
        assert squared.dtype == np.float32 and squared.shape == expected.shape
        np.testing.assert_array_equal(squared.view(np.uint32), expected.view(np.uint32))
    colours = levels(3, 2000)
    reach = vfp_segmentation._prevailing_reach(prevailing, 0.15)
    difference = colours - prevailing[:, None]
    ball = (difference[0] ** 2 + difference[1] ** 2 + difference[2] ** 2) < reach * reach
    near = vfp_segmentation._near_prevailing(colours, prevailing, 0.15)
    np.testing.assert_array_equal(near, ball)
    assert near.any() and not near.all()


def test_the_flat_gathers_are_numpys_indexing():
    """`_colours_at` (a 3-byte take by flat index) is the image's colour at the pixels,
    channels first; `_where` (flat indices, a gather a plane) is np.nonzero's directions and
    points and the estimates and scales there, in its order; a `_scale` passed in gives
    `_squared_contrast`'s and `_edge`'s values without it, to the bit."""
    rng = np.random.default_rng(11)
    image = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
    for count in (0, 1, 7, 3000):
        rows, cols = rng.integers(0, 48, count), rng.integers(0, 64, count)
        colours = vfp_segmentation._colours_at(image, rows * 64 + cols)
        assert colours.dtype == np.float32 and colours.shape == (3, count)
        np.testing.assert_array_equal(colours, np.moveaxis(image[rows, cols], -1, 0))
    seen = rng.integers(0, 256, (3, 8, 500)).astype(np.float32)
    colours = rng.integers(0, 256, (3, 1, 500)).astype(np.float32)
    scale = vfp_segmentation._scale(seen)
    squared = vfp_segmentation._squared_contrast(colours, seen)
    np.testing.assert_array_equal(
        vfp_segmentation._squared_contrast(colours, seen, scale).view(np.uint32),
        squared.view(np.uint32),
    )
    np.testing.assert_array_equal(
        vfp_segmentation._edge(colours, seen, scale), vfp_segmentation._edge(colours, seen)
    )
    for chosen in (squared < 0.05**2, squared < 0.5, np.zeros_like(squared, bool)):
        direction, point, picked, picked_scale = vfp_segmentation._where(chosen, seen, scale)
        expected = np.nonzero(chosen)
        np.testing.assert_array_equal(direction, expected[0])
        np.testing.assert_array_equal(point, expected[1])
        np.testing.assert_array_equal(picked, seen[:, expected[0], expected[1]])
        np.testing.assert_array_equal(picked_scale, scale[expected])


def test_an_estimate_at_pixels_is_the_tables_there_clipped_to_the_frame():
    """`_estimate_at` (4-byte gathers from the `_padded` table) is the table's colour at the
    pixels clipped to the frame, channels first, whatever their shape and count, and one
    step of each direction from them."""
    rng = np.random.default_rng(3)
    table = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
    padded = vfp_segmentation._padded(table, 40)

    def expected(rows, cols):
        return np.moveaxis(table[np.clip(rows, 0, 47), np.clip(cols, 0, 63)], -1, 0)

    for shape in [(7,), (8, 5000), (3, 2, 4), (0,)]:
        rows = rng.integers(-40, 88, shape)
        cols = rng.integers(-40, 104, shape)
        at = vfp_segmentation._estimate_at(padded, rows, cols)
        assert at.dtype == np.float32
        np.testing.assert_array_equal(at, expected(rows, cols))
    broadcast = vfp_segmentation._estimate_at(padded, np.arange(3)[:, None], np.arange(4))
    np.testing.assert_array_equal(broadcast, np.moveaxis(table[:3, :4], -1, 0))
    steps = 20 * np.array([(dv, du) for du, dv in vfp_segmentation._DIRECTIONS])
    rows, cols = rng.integers(0, 48, 300), rng.integers(0, 64, 300)
    stepped = vfp_segmentation._estimate_at(padded, rows, cols, steps)
    np.testing.assert_array_equal(
        stepped, expected(rows[None] + steps[:, :1], cols[None] + steps[:, 1:])
    )
    unpadded = vfp_segmentation._padded(table, 0)
    np.testing.assert_array_equal(
        vfp_segmentation._estimate_at(unpadded, rows, cols), expected(rows, cols)
    )


def test_a_quarter_image_is_opencvs_inter_area():
    """`_quarter` is OpenCV's 4x INTER_AREA to the level, ties included (every sum of a block
    modulo 16 occurs), on sides 4 divides and on others."""
    rng = np.random.default_rng(5)
    images = [rng.integers(0, 256, (480, 640, 3), dtype=np.uint8) for _ in range(2)]
    images.append(rng.integers(0, 256, (123, 457, 3), dtype=np.uint8))
    images.append(rng.integers(0, 256, (6, 8, 3), dtype=np.uint8))
    images.append(render(Scene(family="U", noise_sigma=5.0)).image)
    for image in images:
        height, width = image.shape[:2]
        expected = cv2.resize(image, (width // 4, height // 4), interpolation=cv2.INTER_AREA)
        np.testing.assert_array_equal(vfp_segmentation._quarter(image), expected)
    blocks = images[0][:, :, 0].reshape(120, 4, 160, 4).sum(axis=(1, 3), dtype=int)
    assert set(np.unique(blocks % 16)) == set(range(16))


def test_a_blank_frame_is_one_whose_channels_all_spread_less_than_the_minimum():
    """`check_not_blank` (every 8th row first) raises exactly when every channel's standard
    deviation over the whole frame is under `min_frame_std`: by noise about it, by a detail
    in the rows it skips, and on a rendered frame."""
    config = vfp.VfpConfig()
    rng = np.random.default_rng(7)
    images = [render(Scene(family="U")).image]
    for sigma in np.linspace(1.0, 3.0, 21):
        images.append(np.clip(120 + rng.normal(0.0, sigma, (61, 80, 3)), 0, 255).astype(np.uint8))
    for height in (61, 64):
        detail = np.full((height, 80, 3), 90, np.uint8)
        detail[3:7, 10:70, 1] = 200  # Rows every 8th one misses.
        images += [detail, detail[:, :8]]
    for image in images:
        blank = float(cv2.meanStdDev(image)[1].max()) < config.min_frame_std
        try:
            vfp_segmentation.check_not_blank(image, config)
            raised = False
        except vfp.BlankFrameError:
            raised = True
        assert raised == blank
    assert any(float(cv2.meanStdDev(image)[1].max()) < 2.0 for image in images[1:22])


@pytest.mark.parametrize(("open_px", "close_px"), [(3, 5), (5, 7), (1, 5), (3, 1), (1, 1), (4, 6)])
def test_the_cable_masks_opening_and_closing_in_its_box_are_the_frames(open_px, close_px):
    """`_opened_closed` (in the mask's box grown by the reaches) is OpenCV's opening then
    closing of the whole frame, for masks in the middle, at the frame's border and empty; its
    box holds the result with a pixel to spare (or reaches the frame's border)."""
    config = vfp.VfpConfig(open_px=open_px, close_px=close_px)
    rng = np.random.default_rng(11)
    for rows, cols in [(slice(100, 160), slice(200, 330)), (slice(0, 40), slice(590, 640))]:
        mask = np.zeros((240, 640), np.uint8)
        mask[rows, cols] = (
            rng.random((rows.stop - rows.start, cols.stop - cols.start)) < 0.6
        ) * 255
        expected = mask
        if open_px > 1:
            expected = cv2.morphologyEx(expected, cv2.MORPH_OPEN, vfp_segmentation.disc(open_px))
        if close_px > 1:
            expected = cv2.morphologyEx(expected, cv2.MORPH_CLOSE, vfp_segmentation.disc(close_px))
        result, (box_rows, box_cols) = vfp_segmentation._opened_closed(mask, config)
        np.testing.assert_array_equal(result, expected)
        inside = np.zeros_like(result)
        inside[box_rows.start + 1 : box_rows.stop - 1, box_cols.start + 1 : box_cols.stop - 1] = 1
        inside[:, :1] = inside[:, -1:] = inside[:1] = inside[-1:] = 1
        assert not (result & ~(inside * 255)).any()
    empty = np.zeros((48, 64), np.uint8)
    assert vfp_segmentation._opened_closed(empty, config)[1] is None


def test_the_kept_mask_is_its_pieces():
    """`_components`' kept mask (each piece OR-ed in as 255) is exactly its pieces set to
    255, by flood fill and by whole-frame labels (boxes overlapping), marker colours
    excluded."""
    config = vfp.VfpConfig()
    rng = np.random.default_rng(19)
    for density in (0.3, 0.62):  # Small pieces (flood fill); one large (whole-frame labels).
        mask = ((rng.random((120, 160)) < density) * 255).astype(np.uint8)
        mask = cv2.resize(mask, (640, 480), interpolation=cv2.INTER_NEAREST)
        marker = np.zeros_like(mask)
        marker[200:260, 300:380] = 255
        kept, pieces = vfp_segmentation._components(mask, marker, config)
        expected = np.zeros_like(mask)
        for box, piece in pieces:
            expected[box][piece] = 255
            assert np.count_nonzero(piece) >= config.min_dlo_area_px
        np.testing.assert_array_equal(kept, expected)
        assert pieces and not kept[200:260, 300:380].any()


def test_the_marker_colours_are_hsvs_ranges():
    """`_in_ranges` (per channel, shared saturation and value tests) is OpenCV's inRange of each
    range, or-ed, on every hue, saturation and value level."""
    levels = np.arange(256, dtype=np.uint8)
    hsv = np.stack(np.meshgrid(levels, levels, levels[::5], indexing="ij"), -1).reshape(256, -1, 3)
    for ranges in (
        [[0, 100, 80, 10, 255, 255], [170, 100, 80, 180, 255, 255]],
        [[100, 120, 80, 130, 255, 255]],
        [[0, 0, 0, 179, 255, 40], [20, 50, 50, 40, 200, 255], [90, 50, 50, 95, 200, 255]],
    ):
        expected = np.zeros(hsv.shape[:2], np.uint8)
        for h0, s0, v0, h1, s1, v1 in ranges:
            expected |= cv2.inRange(hsv, np.array([h0, s0, v0]), np.array([h1, s1, v1]))
        np.testing.assert_array_equal(vfp_segmentation._in_ranges(hsv, ranges), expected)


@pytest.mark.parametrize("open_px", [1, 3, 6])
def test_the_marker_opening_in_its_box_is_the_frames(open_px):
    """The marker colours' opening and contours, computed in their box, are those of the whole
    frame: with speckle, a blob at the frame's corner and one beside the marker."""
    image = np.full((120, 160, 3), 200, np.uint8)
    cv2.circle(image, (80, 60), 12, (0, 0, 230), -1)
    cv2.circle(image, (2, 117), 5, (0, 0, 230), -1)
    cv2.circle(image, (97, 60), 2, (0, 0, 230), -1)
    speckle = np.random.default_rng(0).random(image.shape[:2]) < 0.01
    image[speckle] = (0, 0, 230)
    config = vfp.VfpConfig(marker_open_px=open_px, marker_ambiguity_ratio=1.0)
    colour, marker = vfp_segmentation.find_marker(image, config)
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
    expected = vfp_segmentation._in_ranges(hsv, config.marker_hsv_ranges)
    if open_px > 1:
        expected = cv2.morphologyEx(expected, cv2.MORPH_OPEN, vfp_segmentation.disc(open_px))
    np.testing.assert_array_equal(colour, expected)
    contours, _ = cv2.findContours(expected, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    largest = max(contours, key=cv2.contourArea).reshape(-1, 2)
    np.testing.assert_array_equal(marker.contour, largest)


def test_the_upper_quartile_is_numpys():
    """`_upper_quartile` is np.percentile(values, 75) to the bit: of any count, of whole-level
    chromas and of values a few ulps apart (where its rounding decides a tie)."""
    rng = np.random.default_rng(0)
    for count in range(1, 80):
        base = 10 * rng.random()
        for values in (
            100 * rng.random(count),
            np.sqrt(rng.integers(0, 50, count) / 3.0),
            base + np.spacing(base) * rng.integers(-3, 4, count),
        ):
            assert vfp_segmentation._upper_quartile(values) == np.percentile(values, 75)
    # Past halfway, interpolating from the lower statistic would round differently here.
    values = np.array([0.0, 11.586561247077032, 51.60685855478787])
    assert vfp_segmentation._upper_quartile(values) == np.percentile(values, 75)
