"""The VFP's start (point 1, where the cable leaves the marked tool) on frames rendered here:
a shadow by the tool that segments with the cable widens its mask there and draws the
skeleton off the cable, but point 1 stays on the cable where it leaves the tool."""

import cv2
import numpy as np
import pytest

from dlo_drake.perception import vfp
from dlo_drake.testing import Scene, render


@pytest.mark.parametrize("grey", [150, 170])
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_shadow_by_the_tool_does_not_draw_point_1_off_the_cable(grey, side):
    """A grey band (a shadow, between the cable's and the table's grey) 10 px wide beside
    the cable from under the tool to 22 px along it, on either side: point 1 within half a
    pixel of where the drawn centreline leaves the tool, every point within half a pixel of
    the centreline (without the start's check, up to 12 px off)."""
    frame = render(Scene(family="U"))
    start = frame.start_px
    along = frame.visible_px[25] - start
    along /= np.linalg.norm(along)
    across = np.array([-along[1], along[0]])
    image = frame.image.copy()
    corners = [
        start + a * along + side * b * across for a, b in ((-6, 2), (22, 2), (22, 12), (-6, 12))
    ]
    cv2.fillPoly(image, [np.round(np.array(corners) * 16).astype(np.int32)], (grey,) * 3,
                 cv2.LINE_AA, shift=4)  # fmt: skip
    image = cv2.GaussianBlur(image, (0, 0), 1.2)
    result = vfp.detect(image, 10)
    assert np.linalg.norm(result.points_px[0] - start) < 0.5
    off = np.linalg.norm(frame.visible_px[:, None] - result.points_px[None], axis=2).min(axis=0)
    assert off.max() < 0.5
