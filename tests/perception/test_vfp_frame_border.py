"""The VFP's far end by the frame's border, on frames drawn here: a cable that runs out of view
is cut where it leaves the frame, and its end, not seen, is not placed inside a visible end;
the frame's border cutting a cross-section off is no width or colour of the cable's."""

import cv2
import numpy as np

from dlo_drake.perception import vfp, vfp_path, vfp_sampling
from dlo_drake.perception.vfp_config import VfpConfig
from dlo_drake.perception.vfp_segmentation import table_estimate

TABLE = 210
CABLE_BGR = (45, 40, 40)
WIDTH_PX = 7.0
SHAPE = (480, 640)


def drawn(start, end, blur: bool = True):
    """(image, mask) of a straight cable of WIDTH_PX from `start` to `end` (px, (u, v); the
    end may lie off the frame), round caps, anti-aliased; the mask is the cable's pixels."""
    image = np.full((*SHAPE, 3), TABLE, np.uint8)
    points = np.round(np.array([start, end]) * 16).astype(np.int32)
    cv2.line(image, tuple(points[0]), tuple(points[1]), CABLE_BGR, int(WIDTH_PX), cv2.LINE_AA,
             shift=4)  # fmt: skip
    if blur:
        image = cv2.GaussianBlur(image, (0, 0), 0.8)
    mask = np.where(image[:, :, 0] < (TABLE + CABLE_BGR[0]) / 2, 255, 0).astype(np.uint8)
    return image, mask


def line_path(start, end, step: float = 1.0) -> np.ndarray:
    """(M, 2) points `step` px apart from `start` to `end`."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    count = int(np.ceil(np.linalg.norm(end - start) / step)) + 1
    return start + np.linspace(0.0, 1.0, count)[:, None] * (end - start)


def test_a_cross_section_the_frame_cuts_off_is_not_framed():
    """Along a cable half out of view (its centre 2 px inside the top border) no point's
    cross-section is framed and no width is read; along a cable whose cross-section's
    samples reach off the frame but whose run ends on the table inside it (centre 8 px in)
    every point's is, with about the width read along the same cable in the middle of the
    frame."""
    sections = {}
    for v in (2.0, 8.0, 240.0):
        image, _ = drawn((100.0, v), (500.0, v))
        table = table_estimate(image, VfpConfig().background_kernel_px)
        path = line_path((150.0, v), (450.0, v))
        tables = vfp_path.colours_at(table, path)
        normals = np.array(vfp_sampling.unit_normals(path))
        sections[v] = vfp_path._cross_section(
            path, normals, image, tables, 10.0, before=path[:, 0] < 300.0
        )
    _, widths, framed, _ = sections[2.0]
    assert not framed.any() and np.isnan(widths).all()
    for v in (8.0, 240.0):
        assert sections[v][2].all(), v
    # Within 10 %: the table estimate by the border (its median window replicated there)
    # counts the cable a little more than in the middle.
    assert np.allclose(sections[8.0][1], sections[240.0][1], rtol=0.1)


def test_a_cable_running_out_of_the_frame_at_a_slant_is_not_cut_before_an_object():
    """A plain cable leaving the frame's bottom at 20 degrees: the frame's border cuts the
    cross-sections off near the end (the border row replicated would read the cable there
    as wider), but there is no object: the path is kept whole."""
    slope = np.tan(np.radians(20.0))
    start, end = (60.0, 420.0), (560.0, 420.0 + 500.0 * slope)
    image, _ = drawn(start, end)
    table = table_estimate(image, VfpConfig().background_kernel_px)
    exit_u = 60.0 + (479.0 - 420.0) / slope  # Where the centreline meets the bottom row.
    path = line_path((80.0, 420.0 + 20.0 * slope), (exit_u, 479.0))
    kept = vfp_path.cut_at_cable_end(path, image, table, WIDTH_PX / 2, VfpConfig().end_object_px)
    assert len(kept) == len(path)


def test_the_path_stops_where_the_cable_runs_out_of_the_frame():
    """A path that reaches the frame's border and runs on along it (the cable partly out of
    view) is cut where it first comes within the cable's half width + 2 px of the border;
    a path that only starts near the border is kept whole."""
    down = np.column_stack([np.full(200, 300.0), np.linspace(100.0, 477.0, 200)])
    along = np.column_stack([np.linspace(301.0, 600.0, 100), np.full(100, 477.0)])
    path = np.vstack([down, along])
    cut = vfp_path.cut_at_frame_border(path, 3.5, SHAPE)
    assert len(cut) < len(down)
    assert cut[-1, 1] >= 479 - 5.5 > cut[-2, 1]
    whole = vfp_path.cut_at_frame_border(down[::-1][:-20], 3.5, SHAPE)
    assert len(whole) == 180


def test_point_n_of_a_cable_running_out_of_view_is_where_it_leaves_the_frame():
    """A cable running off the frame's top, the frame's top rows faded toward the table (a
    lens's fall-off, a JPEG's edge): its end is not seen, so point N is where the path
    leaves the frame, the same at any `far_end_inset_widths` (no inset inside a faded
    "end")."""
    image, _ = drawn((320.0, 420.0), (330.0, -20.0))
    fade = np.linspace(0.5, 0.0, 3)[:, None, None]
    image[:3] = np.round(image[:3] * (1 - fade) + TABLE * fade).astype(np.uint8)
    cv2.circle(image, (320, 432), 12, (40, 30, 215), -1, cv2.LINE_AA)
    ends = [
        vfp.detect(image, 10, None, VfpConfig(far_end_inset_widths=inset)).points_px[-1]
        for inset in (0.5, 1.8)
    ]
    assert np.allclose(ends[0], ends[1])
    assert ends[0][1] < 2.0 * WIDTH_PX
