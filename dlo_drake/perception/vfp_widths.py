"""The width of a cable mask along a path."""

import cv2
import numpy as np


def mask_half_widths(dlo_mask: np.ndarray, path: np.ndarray) -> np.ndarray:
    """The mask's half width at each (u, v) path point (rounded to its pixel): the distance
    to the nearest pixel off the mask, px."""
    pixels = np.rint(path).astype(int)
    height, width = dlo_mask.shape
    u0, v0 = np.maximum(pixels.min(axis=0) - 40, 0)
    u1, v1 = np.minimum(pixels.max(axis=0) + 41, (width, height))
    box = np.pad(dlo_mask[v0:v1, u0:u1], 1)
    distance = cv2.distanceTransform(box, cv2.DIST_L2, 3)
    u = np.clip(pixels[:, 0] - u0 + 1, 0, box.shape[1] - 1)
    v = np.clip(pixels[:, 1] - v0 + 1, 0, box.shape[0] - 1)
    return distance[v, u]
