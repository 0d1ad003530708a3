"""An image's colours and a mask's pixels at sub-pixel (u, v) points along a path."""

import cv2
import numpy as np


def colours_at(image, points: np.ndarray) -> np.ndarray:
    """(K, 3) float BGR of `image` at the sub-pixel (u, v) `points`, bilinear."""
    return (
        cv2.remap(
            image,
            points[:, 0].astype(np.float32)[None, :],
            points[:, 1].astype(np.float32)[None, :],
            cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_REPLICATE,
        )
        .reshape(-1, 3)
        .astype(float)
    )


def in_mask(mask: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Whether each (u, v) point's pixel is set in `mask` (points off the image are not)."""
    u, v = np.rint(points).astype(int).T
    ok = (u >= 0) & (v >= 0) & (u < mask.shape[1]) & (v < mask.shape[0])
    inside = np.zeros(len(points), bool)
    inside[ok] = mask[v[ok], u[ok]] > 0
    return inside
