"""The far end of the VFP's centreline on frames drawn here: half a cable width inside the
cable's visible end (where the outline's medial axis ends), and a cable's width read from the
image, not from a mask that a shadow widens."""

import cv2
import numpy as np
import pytest
from scipy.ndimage import median_filter
from scipy.spatial import cKDTree

from dlo_drake.perception import vfp_path, vfp_sampling
from dlo_drake.perception.vfp_config import VfpConfig
from dlo_drake.perception.vfp_segmentation import table_contrast, table_estimate

TABLE = 210
CABLE_BGR = (45, 40, 40)
WIDTH_PX = 7


def straight_cable(end_u: float = 400.0):
    """(image, table, cable-dark image) of a horizontal cable from u = 100 to `end_u` at
    v = 240 (round caps: the visible end is half a width beyond `end_u`)."""
    image = np.full((480, 640, 3), TABLE, np.uint8)
    half = WIDTH_PX / 2
    body = np.array([(100, 240 - half), (end_u, 240 - half), (end_u, 240 + half),
                     (100, 240 + half)])  # fmt: skip
    cv2.fillPoly(image, [np.round(body * 16).astype(np.int32)], CABLE_BGR, cv2.LINE_AA, shift=4)
    cv2.circle(image, (int(end_u * 16), 240 * 16), int(half * 16), CABLE_BGR, -1, cv2.LINE_AA,
               shift=4)  # fmt: skip
    image = cv2.GaussianBlur(image, (0, 0), 0.8)
    table = table_estimate(image, VfpConfig().background_kernel_px)
    dark = 255 - cv2.convertScaleAbs(table_contrast(image, table, VfpConfig()), alpha=255.0)
    return image, table, dark


def path_to(end_u: float) -> np.ndarray:
    u = np.append(np.arange(120.0, end_u, 1.0), end_u)
    return np.column_stack([u, np.full(len(u), 240.0)])


def test_an_overshooting_far_end_is_pulled_back_to_half_a_width_inside_the_cable():
    """A path running past the cable onto its halo (a mask grown by blur) ends where the
    drawn centreline ends, within half a pixel."""
    image, table, _ = straight_cable()
    for overshoot in (0.0, 4.0, 8.0):
        path = vfp_path.place_far_end(path_to(400.0 + overshoot), image, table, 3.5)
        assert abs(path[-1, 0] - 400.0) < 0.5, overshoot
        assert np.allclose(path[:, 1], 240.0)
        assert np.all(np.diff(path[:, 0]) > 0)


def test_the_far_end_inset_is_counted_in_cable_widths_from_the_visible_end():
    """With `inset_widths` w the path ends w of the cable's widths inside the visible end:
    0.5 ends at the drawn centreline's end, and each further width of inset moves the end
    back by the drawn cable's width (7 px, about 8 px at half contrast with its anti-aliased
    edges), linearly within half a pixel."""
    image, table, _ = straight_cable()
    ends = {
        inset: vfp_path.place_far_end(path_to(404.0), image, table, 3.5, inset)[-1, 0]
        for inset in (0.5, 1.0, 1.5, 2.5)
    }
    assert abs(ends[0.5] - 400.0) < 0.5
    width = ends[0.5] - ends[1.5]
    assert WIDTH_PX <= width <= WIDTH_PX + 2.0
    for inset, end in ends.items():
        assert abs(end - (ends[0.5] - (inset - 0.5) * width)) < 0.5, inset


def test_a_far_end_short_of_the_cable_is_kept():
    """The path is never extended: a skeleton ends short of the cable only at an object."""
    image, table, _ = straight_cable()
    path = path_to(390.0)
    assert np.array_equal(vfp_path.place_far_end(path, image, table, 3.5), path)


def test_the_width_across_a_cable_ignores_a_faint_shadow_beside_it():
    """`cable_edges` finds the cable's edges at half its contrast: a shadow of a fifth of
    its contrast along one side, which a hysteresis mask takes in, leaves the width alone."""
    image, _, plain_dark = straight_cable()
    path = path_to(380.0)
    left, right, *_ = vfp_path.cable_edges(path, 10.0, plain_dark)
    plain = right - left
    shadowed = image.copy()
    cv2.rectangle(shadowed, (200, 243), (300, 250), (175, 175, 175), -1)
    shadowed = np.where(image < TABLE - 1, image, shadowed)
    table = table_estimate(shadowed, VfpConfig().background_kernel_px)
    dark = 255 - cv2.convertScaleAbs(table_contrast(shadowed, table, VfpConfig()), alpha=255.0)
    left, right, has_left, has_right, _ = vfp_path.cable_edges(path, 10.0, dark)
    assert np.all(has_left & has_right)
    assert np.all(np.abs((right - left) - plain) < 0.5)
    # The mask's width there (the hysteresis's weak level) does grow by the shadow.
    weak = table_contrast(shadowed, table, VfpConfig()) >= VfpConfig().table_contrast_low
    assert weak[230:256, 250].sum() >= weak[230:256, 350].sum() + 3


def striped_cable(ferrule_px: float = 0.0):
    """(image, table) of a yellow cable from u = 100 to 400 at v = 240 with
    green stretches 30 px long every 60 px and a green last 35 px (a yellow-green earth wire),
    the yellow stretch before it; optionally a black ferrule over its last `ferrule_px`."""
    image = np.full((480, 640, 3), TABLE, np.uint8)
    half = WIDTH_PX / 2

    def stretch(u0, u1, bgr):
        body = np.array([(u0, 240 - half), (u1, 240 - half), (u1, 240 + half), (u0, 240 + half)])
        cv2.fillPoly(image, [np.round(body * 16).astype(np.int32)], bgr, cv2.LINE_AA, shift=4)

    stretch(100, 400, (40, 200, 210))
    for u0 in (160, 220, 280, 365):
        stretch(u0, min(u0 + 30, 400) if u0 < 365 else 400, (40, 140, 30))
    if ferrule_px:
        stretch(400 - ferrule_px, 400 + 2, (30, 30, 30))
    image = cv2.GaussianBlur(image, (0, 0), 0.8)
    return image, table_estimate(image, VfpConfig().background_kernel_px)


def test_a_striped_cable_is_not_cut_where_its_other_colour_comes_back():
    """A cable of two colours along its length (an earth wire's stripes) ends on the colour it
    shows further back: not an object at its end, the path is kept; a black ferrule on the same
    cable, a colour it shows nowhere, is still cut off."""
    config = VfpConfig()
    image, table = striped_cable()
    path = path_to(398.0)
    kept = vfp_path.cut_at_cable_end(path, image, table, WIDTH_PX / 2, config.end_object_px)
    assert len(kept) == len(path)
    image, table = striped_cable(ferrule_px=12.0)
    cut = vfp_path.cut_at_cable_end(path, image, table, WIDTH_PX / 2, config.end_object_px)
    assert abs(cut[-1, 0] - 388.0) < 3.0


def test_a_stripe_drifting_onto_the_centre_of_the_cable_is_not_an_object():
    """A yellow cable 14 px wide with a green stripe 3 px wide along its side that drifts onto
    its centre over its last 50 px (the cable rolls): the centre shows a colour it showed
    nowhere before, but across the cable the colour stays the cable's: the path is kept."""
    config = VfpConfig()
    width, yellow, green = 14.0, (40, 200, 210), (40, 140, 30)
    # Drawn 4 times finer, then averaged down: edges blurred as a camera's are.
    v, u = (np.mgrid[0 : 480 * 4, 0 : 640 * 4] + 0.5) / 4.0
    stripe_v = 240.0 + 4.5 * np.clip((370.0 - u) / 20.0, 0.0, 1.0)
    fine = np.full((*u.shape, 3), TABLE, np.uint8)
    fine[(np.abs(v - 240.0) <= width / 2) & (u >= 100.0) & (u <= 400.0)] = yellow
    fine[(np.abs(v - stripe_v) <= 1.5) & (u >= 100.0) & (u <= 400.0)] = green
    image = cv2.resize(fine, (640, 480), interpolation=cv2.INTER_AREA)
    table = table_estimate(image, config.background_kernel_px)
    path = path_to(398.0)
    assert np.linalg.norm(image[240, 385].astype(float) - image[240, 250]) > 100.0
    kept = vfp_path.cut_at_cable_end(path, image, table, width / 2, config.end_object_px)
    assert len(kept) == len(path)


def two_tone_cable(roll: bool = True, collar: bool = False):
    """(image, table) of a cable 8 px wide from u = 100 to 400 at v = 240, yellow along its
    upper side and green along its lower one, the yellow fainter against the table than half
    the green; with `roll` the boundary between the two drifts by 1.5 px across the centre
    over u = 345 to 365 (the cable rolls: the centre turns green); with `collar` a black
    collar 10 px wide over u = 372 to 382, then a grey pin 2.5 px wide to u = 398."""
    yellow, green = (100, 200, 210), (60, 130, 50)
    # Drawn 4 times finer, then averaged down: edges blurred as a camera's are.
    v, u = (np.mgrid[0 : 480 * 4, 0 : 640 * 4] + 0.5) / 4.0
    boundary = 240.75 - (1.5 * np.clip((u - 345.0) / 20.0, 0.0, 1.0) if roll else 0.0)
    length = (u >= 100.0) & (u <= (372.0 if collar else 400.0))
    fine = np.full((*u.shape, 3), TABLE, np.uint8)
    fine[(np.abs(v - 240.0) <= 4.0) & length & (v < boundary)] = yellow
    fine[(np.abs(v - 240.0) <= 4.0) & length & (v >= boundary)] = green
    if collar:
        fine[(np.abs(v - 240.0) <= 5.0) & (u > 372.0) & (u <= 382.0)] = (30, 30, 30)
        fine[(np.abs(v - 240.0) <= 1.25) & (u > 382.0) & (u <= 398.0)] = (150, 150, 150)
    image = cv2.resize(fine, (640, 480), interpolation=cv2.INTER_AREA)
    return image, table_estimate(image, VfpConfig().background_kernel_px)


def test_a_two_tone_cable_rolling_at_its_end_is_not_cut_and_a_collar_on_it_is():
    """The centre of a two-tone cable turns from its faint tone to its dark one as the cable
    rolls near its end: measured at half the centre's contrast its width would shrink to the
    dark tone's, and the colour at its centre be one the cable showed nowhere; across the
    whole cable neither changes much, and the path is kept. A black collar wider than the
    cable, then a thin pin, is still cut off where the collar begins."""
    config = VfpConfig()
    path = path_to(398.0)
    image, table = two_tone_cable()
    assert image[240, 385, 1] < image[240, 250, 1] - 40  # The centre does turn green.
    kept = vfp_path.cut_at_cable_end(path, image, table, 4.0, config.end_object_px)
    assert len(kept) == len(path)
    image, table = two_tone_cable(collar=True)
    cut = vfp_path.cut_at_cable_end(path, image, table, 4.0, config.end_object_px)
    assert abs(cut[-1, 0] - 372.0) < 3.0


def test_a_collar_of_another_hue_is_cut_off_though_closer_in_colour_than_the_table():
    """A blue collar on a black cable, as wide as it, then a grey pin: the collar's colour is
    off the cable's by less than a third of the cable's contrast with the table, but it is a
    change of hue, not a mix of the cable's colour with the table's (its blurred edges) or
    with black (its shading): the path is cut where the collar begins, not at the pin."""
    config = VfpConfig()
    cable, collar = np.array(CABLE_BGR, float), np.array((130, 40, 35), float)
    # Drawn 4 times finer, then averaged down: edges blurred as a camera's are.
    v, u = (np.mgrid[0 : 480 * 4, 0 : 640 * 4] + 0.5) / 4.0
    fine = np.full((*u.shape, 3), TABLE, np.uint8)
    fine[(np.abs(v - 240.0) <= WIDTH_PX / 2) & (u >= 100.0) & (u <= 386.0)] = CABLE_BGR
    fine[(np.abs(v - 240.0) <= WIDTH_PX / 2) & (u > 386.0) & (u <= 398.0)] = collar
    fine[(np.abs(v - 240.0) <= 1.25) & (u > 398.0) & (u <= 412.0)] = (150, 150, 150)
    image = cv2.resize(fine, (640, 480), interpolation=cv2.INTER_AREA)
    table = table_estimate(image, config.background_kernel_px)
    assert np.linalg.norm(collar - cable) < np.linalg.norm(cable - TABLE) / 3.0
    path = path_to(410.0)
    cut = vfp_path.cut_at_cable_end(path, image, table, WIDTH_PX / 2, config.end_object_px)
    assert abs(cut[-1, 0] - 386.0) < 3.0


def test_off_mixes_is_the_distance_from_the_cable_table_and_cable_black_plane():
    """A blend of the cable's colour with the table's or with black is 0 off the mixes; a
    colour off that plane is its distance from it; with a black cable the plane collapses to
    the line to the table."""
    cable, table = np.array([40.0, 60.0, 160.0]), np.array([200.0, 205.0, 210.0])
    mixes = np.array(
        [cable, 0.3 * cable + 0.7 * table, 0.5 * cable, 0.2 * (0.6 * cable + 0.4 * table)]
    )
    assert np.allclose(vfp_path._off_mixes(mixes, cable, table), 0.0, atol=1e-9)
    normal = np.cross(table - cable, -cable)
    normal /= np.linalg.norm(normal)
    off = vfp_path._off_mixes((cable + 12.0 * normal)[None], cable, table)
    assert off[0] == pytest.approx(12.0)
    black = np.array([10.0, 10.0, 10.0])
    sideways = np.cross(table - black, [1.0, 0.0, 0.0])
    sideways /= np.linalg.norm(sideways)
    line = vfp_path._off_mixes(np.array([0.5 * (black + table) + 9.0 * sideways]), black, table)
    assert line[0] == pytest.approx(9.0)


def test_the_cross_section_reads_a_plain_cable_s_width_and_colour():
    """On the drawn cable the half width (the integral of the shares, capped at 1 above half
    the contrast) is within half a pixel of half the width `cable_edges` reads at half
    contrast, and the same all along; the colour (share-weighted, so mixed a little with the
    anti-aliased edges) is a blend of the cable's and the table's, under a quarter of the way
    to the table."""
    image, table, dark = straight_cable()
    path = path_to(380.0)
    before = (path[:, 0] > 200.0) & (path[:, 0] < 300.0)
    tables = vfp_path.colours_at(table, path)
    normals = np.array(vfp_sampling.unit_normals(path))
    colours, widths, *_ = vfp_path._cross_section(path, normals, image, tables, 10.0, before)
    left, right, *_ = vfp_path.cable_edges(path, 10.0, dark)
    body = (path[:, 0] > 150.0) & (path[:, 0] < 350.0)
    assert np.all(np.abs(widths[body] - 0.5 * np.median((right - left)[body])) < 0.5)
    assert np.ptp(widths[body]) < 0.05
    cable, table_bgr = np.array(CABLE_BGR, float), np.full(3, float(TABLE))
    assert np.all(vfp_path._off_mixes(colours[body], cable, table_bgr) < 2.0)
    assert np.all(
        np.linalg.norm(colours[body] - cable, axis=1) < 0.25 * np.linalg.norm(table_bgr - cable)
    )


def test_nanmedian_rows_is_numpys_nanmedian():
    """The widths' running median: np.nanmedian's values exactly, for odd, even and no
    non-NaN values in a row."""
    rows = np.random.default_rng(1).uniform(0.0, 9.0, (400, 5))
    rows[np.random.default_rng(2).random(rows.shape) < 0.3] = np.nan
    rows[:3] = [[1.0, np.nan, 2.0, np.nan, 4.0], [np.nan, 3.0, 1.0, np.nan, np.nan], [np.nan] * 5]
    with pytest.warns(RuntimeWarning):  # np.nanmedian's for the all-NaN row.
        expected = np.nanmedian(rows, axis=1)
    assert np.array_equal(vfp_path._nanmedian_rows(rows), expected, equal_nan=True)


def test_arc_length_and_unit_normals_are_numpys_values():
    """The per-coordinate forms give np.linalg.norm's arc lengths and np.gradient's unit
    normals exactly, on float and on integer (skeleton pixel) paths."""
    rng = np.random.default_rng(3)
    for path in (np.cumsum(rng.normal(0.0, 1.0, (300, 2)), axis=0), rng.integers(0, 99, (50, 2))):
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
        assert np.array_equal(vfp_sampling.arc_length(path), arc)
        tangent = np.gradient(path.astype(float), axis=0)
        tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
        normal_u, normal_v = vfp_sampling.unit_normals(path)
        assert np.array_equal(normal_u, -tangent[:, 1]) and np.array_equal(normal_v, tangent[:, 0])


def test_median_is_numpys_median():
    """The path stages' median: np.median's values exactly, over 1-D and per column of 2-D
    arrays of odd and even lengths, NaN where a column has one."""
    rng = np.random.default_rng(4)
    for shape in ((31,), (32,), (31, 3), (32, 3), (1, 3)):
        values = rng.normal(100.0, 30.0, shape)
        assert np.array_equal(vfp_path._median(values), np.median(values, axis=0))
        values[0] = np.nan
        assert np.array_equal(vfp_path._median(values), np.median(values, axis=0), equal_nan=True)


def test_off_frame_is_each_sample_s_test():
    """The cross-section's samples off the frame: the test of every (u, v) sample exactly,
    from the rows with an end off it (None where no sample is off), for sections across and
    along each border and in its corners."""
    rng = np.random.default_rng(5)
    offsets = np.arange(-10.0, 10.0 + 1e-9, 0.5)
    for centre_u, centre_v in ((320.0, 240.0), (3.0, 240.0), (636.5, 100.0), (2.0, 478.0)):
        points = np.column_stack(
            [centre_u + rng.normal(0, 4, 200), centre_v + rng.normal(0, 4, 200)]
        )
        angle = rng.uniform(0.0, 2.0 * np.pi, 200)
        u = offsets * np.cos(angle)[:, None] + points[:, 0, None]
        v = offsets * np.sin(angle)[:, None] + points[:, 1, None]
        expected = (u < 0.0) | (v < 0.0) | (u > 639.0) | (v > 479.0)
        outside = vfp_path._off_frame(u, v, (480, 640, 3))
        assert np.array_equal(np.zeros(u.shape, bool) if outside is None else outside, expected)
        assert (outside is None) == (centre_u == 320.0)


def test_run_ends_bound_the_accumulated_runs():
    """The run of samples around the middle: the columns strictly between `_run_ends`' left
    and right are the logical_and.accumulate from the middle each way, for rows all on, all
    off and mixed."""
    rng = np.random.default_rng(6)
    on = rng.random((500, 41)) < 0.9
    on[0], on[1], on[2, 20] = True, False, False
    middle = 20
    inside = np.zeros_like(on)
    inside[:, middle:] = np.logical_and.accumulate(on[:, middle:], axis=1)
    inside[:, : middle + 1] = np.logical_and.accumulate(on[:, middle::-1], axis=1)[:, ::-1]
    right, left = vfp_path._run_ends(on, middle)
    columns = np.arange(on.shape[1])
    assert np.array_equal((columns < right[:, None]) & (columns > left[:, None]), inside)
    assert np.array_equal(right, middle + inside[:, middle:].sum(axis=1))
    assert np.array_equal(left, middle - inside[:, : middle + 1].sum(axis=1))


def test_running_median_is_scipys_median_filter_per_column():
    """The colours' running median: scipy's 1-D median filter (mode "nearest") of each column
    exactly, on values with ties, for windows longer than the array too."""
    rng = np.random.default_rng(7)
    for count, window in ((400, 15), (37, 9), (5, 13), (2, 3), (1, 7)):
        for values in (rng.normal(100.0, 30.0, (count, 3)), rng.integers(0, 4, (count, 3)) * 1.0):
            expected = np.column_stack(
                [median_filter(column, window, mode="nearest") for column in values.T]
            )
            running = vfp_path._running_median(values, window)
            assert running.flags.c_contiguous and np.array_equal(running, expected)


def test_the_cable_share_is_the_colours_fraction_of_the_way_from_the_table_to_the_cable():
    """`_cable_share` at points whose colour is the table's plus t of the way to the cable's
    (per column of a drawn ramp) is t, to rounding; `_to_cable` is the cable's colour less the
    table's, and None for a cable under 20 grey levels from the table."""
    table_bgr, cable_bgr = np.array([200.0, 190.0, 180.0]), np.array([40.0, 90.0, 160.0])
    fractions = np.linspace(0.0, 1.0, 101)
    row = np.round(table_bgr + fractions[:, None] * (cable_bgr - table_bgr)).astype(np.uint8)
    image = np.repeat(row[None], 5, axis=0)
    table = np.broadcast_to(table_bgr.astype(np.uint8), image.shape).copy()
    cable_points = np.column_stack([np.full(9, 100.0), np.arange(9) % 5])
    to_cable = vfp_path._to_cable(image, table, cable_points)
    assert np.allclose(to_cable, cable_bgr - table_bgr)
    points = np.column_stack([np.arange(101.0), np.full(101, 2.0)])
    share = vfp_path._cable_share(image, table, points, to_cable)
    # Each channel rounded by at most half a grey level.
    assert np.allclose(share, fractions, atol=1.0 / np.linalg.norm(cable_bgr - table_bgr))
    faint = np.repeat(np.round(table_bgr - 10.0).astype(np.uint8)[None, None], 5, axis=0)
    faint = np.repeat(faint, 101, axis=1)
    assert vfp_path._to_cable(faint, table, cable_points) is None


def plain_cable_edges(path, reach, gray):
    """`cable_edges` as first written: np.mean's table level, a max over the 3 middle samples,
    2-D gathers."""
    offsets = np.arange(-reach, reach + 1e-9, 0.5)
    normal_u, normal_v = vfp_sampling.unit_normals(path)
    profile = cv2.remap(
        np.asarray(gray, np.float32),
        (offsets * normal_u[:, None] + path[:, :1]).astype(np.float32),
        (offsets * normal_v[:, None] + path[:, 1:]).astype(np.float32),
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REPLICATE,
    )
    table = np.maximum(profile[:, :3].mean(axis=1), profile[:, -3:].mean(axis=1))
    darkness = table[:, None] - profile
    middle = len(offsets) // 2
    half = 0.5 * darkness[:, middle - 1 : middle + 2].max(axis=1)
    below = darkness < half[:, None]
    left_below, right_below = below[:, middle - 1 :: -1], below[:, middle + 1 :]
    left = middle - 1 - left_below.argmax(axis=1)
    right = middle + 1 + right_below.argmax(axis=1)
    dark = half > 4.0
    rows = np.arange(len(path))

    def crossing(outer, inner):
        d_out, d_in = darkness[rows, outer], darkness[rows, inner]
        with np.errstate(invalid="ignore", divide="ignore"):
            fraction = np.clip((half - d_out) / (d_in - d_out), 0.0, 1.0)
        return offsets[outer] + fraction * (offsets[inner] - offsets[outer])

    return (
        crossing(left, np.minimum(left + 1, middle)),
        crossing(right, np.maximum(right - 1, middle)),
        left_below.any(axis=1) & dark,
        right_below.any(axis=1) & dark,
        np.column_stack([normal_u, normal_v]),
    )


@pytest.mark.parametrize("kind", ["cable", "noise", "flat", "float"])
def test_cable_edges_is_the_plain_formula(kind):
    """To the bit, NaNs (no edge: 0 / 0) included, on a drawn cable, noise (float32 sums of
    three arbitrary levels, whose rounding np.mean's order sets), a flat frame and float
    grey levels; paths across the frame's border too."""
    rng = np.random.default_rng(["cable", "noise", "flat", "float"].index(kind))
    gray = {
        "cable": lambda: straight_cable()[2],
        "noise": lambda: rng.integers(0, 256, (480, 640), dtype=np.uint8),
        "flat": lambda: np.full((480, 640), 128, np.uint8),
        "float": lambda: (rng.random((480, 640)) * 255).astype(np.float32),
    }[kind]()
    for reach in (3.0, 6.25, 10.0):
        for path in (
            path_to(380.0) + rng.normal(scale=0.3, size=(261, 2)),
            np.cumsum(rng.normal(size=(400, 2)), axis=0) + np.array([320.0, 240.0]),
            np.column_stack([np.linspace(-5.0, 200.0, 300), np.linspace(2.0, 478.0, 300)]),
        ):
            new, plain = (
                vfp_path.cable_edges(path, reach, gray),
                plain_cable_edges(path, reach, gray),
            )
            for a, b in zip(new, plain, strict=True):
                np.testing.assert_array_equal(a, b)


def plain_cut_at_cable_end(path, image, table, half_width, zone_px, tree=cKDTree):
    """`cut_at_cable_end` as first written: the cross-sections of the whole path at once."""
    arc = vfp_path.arc_length(path)
    zone_start = arc[-1] - max(8.0 * half_width + 10.0, zone_px)
    fade_start = arc[-1] - 1.0
    before = (arc >= zone_start - 30.0) & (arc < zone_start)
    if zone_start < 20.0 or before.sum() < 10:
        return path
    window = int(2 * half_width + 3) | 1
    tables = vfp_path.colours_at(table, path)
    normals = np.array(vfp_sampling.unit_normals(path))
    colours, widths, framed, _ = vfp_path._cross_section(
        path, normals, image, tables, 2.0 * half_width + 3.0, before=before
    )
    colours = vfp_path._running_median(colours, window)
    cable = vfp_path._median(colours[before])
    table_bgr = vfp_path._median(tables[before])
    contrast = float(np.linalg.norm(cable - table_bgr))
    if contrast < 10.0:
        return path
    # A colour change counts when it exceeds a third of the contrast and 6 times the colour's
    # own spread along the cable before (its median distance from the cable's colour: shading
    # and highlights on a cable about as light as the table).
    spread = float(vfp_path._median(np.linalg.norm(colours[before] - cable, axis=1)))
    limit = max(contrast / 3.0, 6.0 * spread)
    # The cable's colours: along the path from a window past the marker to the zone.
    reference = colours[(arc >= window) & (arc < zone_start)]
    # Only the zone's points can be cut at (the last is spared): the tests below only there.
    zone = np.flatnonzero((arc >= zone_start) & (arc < fade_start))
    if zone.size < 3:
        return path
    distance = np.linalg.norm(colours[zone] - cable, axis=1)
    # A change of hue counts from a sixth of the contrast (and 6 times its spread before): a mix of
    # the cable's colour with the table's (its blurred edges) or with black (its shading) has
    # none, a blue collar on a black cable does.
    hue = vfp_path._off_mixes(colours, cable, table_bgr)
    hue_limit = max(contrast / 6.0, 6.0 * float(vfp_path._median(hue[before])))
    # Where the frame's border cuts the cross-section off, its colour is a part of the cable's.
    other = ((distance > limit) | (hue[zone] > hue_limit)) & framed[zone]
    # A colour is the cable's where the cable shows one within a third of the limit of it
    # over 2 widths of arc or more (a striped cable's colours, a slow change of light along
    # it); a glare or a stain a few pixels long does not make an object's colour the cable's.
    # Each point's count is its own query: only the points off in colour are asked.
    if other.any():
        seen = tree(reference).query_ball_point(
            colours[zone[other]], limit / 3.0, return_length=True
        )
        other[other] = seen < max(4.0 * half_width, 5.0)
    # The widths' running median over 5 points (the ends repeated beyond them), from the 30 px
    # before the zone on.
    first = int(np.argmax(before))
    windows = np.arange(first, len(widths))[:, None] + np.arange(-2, 3)
    widths = vfp_path._nanmedian_rows(widths[np.clip(windows, 0, len(widths) - 1)])
    measured = before[first:] & np.isfinite(widths)
    if measured.sum() < 5:
        return path
    width = max(float(vfp_path._median(widths[measured])), 1.0)
    # As for the colour: a width change counts when it also exceeds 6 times the width's own
    # spread there (its median distance from the cable's width).
    width_spread = float(vfp_path._median(np.abs(widths[measured] - width)))
    with np.errstate(invalid="ignore"):
        wider = np.abs(widths[zone - first] - width) > max(width / 3.0, 1.0, 6.0 * width_spread)
    # The zone is one run of points: a run of 3 bad ones in it is one in the path.
    bad = other | wider
    run = bad[:-2] & bad[1:-1] & bad[2:]
    if not run.any():
        return path
    return path[: int(zone[0] + np.argmax(run)) + 1]


@pytest.mark.parametrize("half_width", [1.0, 3.5, 6.0])
def test_cut_at_cable_end_is_the_plain_formula(half_width, monkeypatch):
    """To the bit, kept and cut paths, with and without colours off the cable's (the
    cross-sections of the path's start then taken too), short paths (all taken at once); and
    so are the colours it tests (from the 30 px before the zone on) and the cable's colours
    along the path it asks about them."""
    seen = []
    off_mixes, tree = vfp_path._off_mixes, vfp_path.cKDTree

    def spy_off_mixes(colours, cable, table_bgr):
        seen.append(("colours", colours, cable, table_bgr))
        return off_mixes(colours, cable, table_bgr)

    def spy_tree(reference):
        seen.append(("reference", reference))
        return tree(reference)

    monkeypatch.setattr(vfp_path, "_off_mixes", spy_off_mixes)
    monkeypatch.setattr(vfp_path, "cKDTree", spy_tree)
    rng = np.random.default_rng(int(half_width * 2))
    frames = [striped_cable(), striped_cable(ferrule_px=12.0), two_tone_cable(),
              two_tone_cable(collar=True), straight_cable()[:2]]  # fmt: skip
    noise = rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)
    frames.append((noise, cv2.GaussianBlur(noise, (0, 0), 5.0)))
    cuts = asked = 0
    for image, table in frames:
        for path in (
            path_to(398.0),
            path_to(398.0)[200:],
            path_to(398.0)[-80:],
            path_to(398.0) + rng.normal(scale=0.4, size=(279, 2)),
            np.column_stack([np.linspace(2.0, 600.0, 700), np.linspace(1.0, 470.0, 700)]),
        ):
            for zone_px in (0.0, 40.0):
                seen.clear()
                new = vfp_path.cut_at_cable_end(path, image, table, half_width, zone_px)
                new_seen = seen[:]
                seen.clear()
                plain = plain_cut_at_cable_end(path, image, table, half_width, zone_px, spy_tree)
                np.testing.assert_array_equal(new, plain)
                cuts += len(new) < len(path)
                assert [s[0] for s in new_seen] == [s[0] for s in seen]
                arc = vfp_path.arc_length(path)
                zone_start = arc[-1] - max(8.0 * half_width + 10.0, zone_px)
                tested = len(path) - np.argmax(arc >= zone_start - 30.0)
                for a, b in zip(new_seen, seen, strict=True):
                    if a[0] == "colours":
                        np.testing.assert_array_equal(a[1][-tested:], b[1][-tested:])
                        np.testing.assert_array_equal(a[2], b[2])
                        np.testing.assert_array_equal(a[3], b[3])
                    else:
                        np.testing.assert_array_equal(a[1], b[1])
                        asked += 1
    assert cuts >= 3 and asked >= 5


def test_cross_sections_in_parts_are_the_whole_s():
    """Each point's cross-section is its own: taken in two parts (one cut by the frame's
    border, one not) at the whole's level, the same values as all at once."""
    rng = np.random.default_rng(5)
    image, table = two_tone_cable(collar=True)
    path = np.column_stack([np.linspace(100.0, 639.0, 500), np.linspace(240.0, 470.0, 500)])
    path += rng.normal(scale=0.3, size=path.shape)
    normals, tables = np.array(vfp_sampling.unit_normals(path)), vfp_path.colours_at(table, path)
    before = np.arange(500) < 100
    whole = vfp_path._cross_section(path, normals, image, tables, 7.0, before=before)
    for split in (1, 17, 250, 499):
        parts = [
            vfp_path._cross_section(path[s], normals[:, s], image, tables[s], 7.0, level=whole[3])
            for s in (slice(None, split), slice(split, None))
        ]
        for k in range(3):
            np.testing.assert_array_equal(np.concatenate([p[k] for p in parts]), whole[k])
