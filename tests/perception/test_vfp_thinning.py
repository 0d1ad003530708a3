"""The VFP's thinning is OpenCV's (`cv2.ximgproc.thinning`), pixel for pixel: on random blobs,
lines and noise, and on a rendered cable's mask."""

import cv2
import numpy as np
import pytest

from dlo_drake.perception import vfp, vfp_segmentation
from dlo_drake.perception.vfp_config import THINNING_TYPES
from dlo_drake.perception.vfp_thinning import thinned
from dlo_drake.testing import Scene, render


def opencv_thinned(mask: np.ndarray, thinning_type: int):
    """OpenCV's thinning of `mask` with a one-pixel border, as `thinned` returns it."""
    thin = cv2.ximgproc.thinning(np.pad(mask.astype(np.uint8) * 255, 1), thinningType=thinning_type)
    rows, cols = np.nonzero(thin)
    return rows - 1, cols - 1


def random_masks(count: int):
    rng = np.random.default_rng(3)
    for k in range(count):
        height, width = rng.integers(1, 70, 2)
        mask = (rng.random((height, width)) < rng.random()).astype(np.uint8)
        if k % 2:
            mask = cv2.dilate(mask, np.ones((3, 3), np.uint8), iterations=int(rng.integers(1, 4)))
        if k % 3 == 0:
            mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8))
        yield mask > 0


@pytest.mark.parametrize("name", list(THINNING_TYPES))
def test_thinned_is_opencvs_on_random_masks(name):
    thinning_type = THINNING_TYPES[name]
    for mask in random_masks(150):
        ours, opencv = thinned(mask, thinning_type), opencv_thinned(mask, thinning_type)
        assert all(np.array_equal(a, b) for a, b in zip(ours, opencv, strict=True))


@pytest.mark.parametrize("name", list(THINNING_TYPES))
def test_thinned_is_opencvs_on_a_cable(name):
    image = render(Scene(family="S", noise_sigma=5.0, seed=1)).image
    config = vfp.VfpConfig()
    marker_colour, _ = vfp_segmentation.find_marker(image, config)
    _, pieces, _, _ = vfp_segmentation.segment_dlo(image, marker_colour, config)
    assert pieces
    for _, piece in pieces:
        ours, opencv = (
            thinned(piece, THINNING_TYPES[name]),
            opencv_thinned(piece, THINNING_TYPES[name]),
        )
        assert all(np.array_equal(a, b) for a, b in zip(ours, opencv, strict=True))
