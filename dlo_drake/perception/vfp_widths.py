"""The width of a cable mask along a path."""

import cv2
import numpy as np


def mask_half_widths(dlo_mask: np.ndarray, path: np.ndarray) -> np.ndarray:
    """The mask's half width at each (u, v) path point (rounded to its pixel): the distance
    to the nearest pixel off the mask, px."""
    u, v = (path if path.dtype.kind in "iu" else np.rint(path).astype(int)).T
    height, width = dlo_mask.shape
    u0, v0 = max(int(u.min()) - 40, 0), max(int(v.min()) - 40, 0)
    u1, v1 = min(int(u.max()) + 41, width), min(int(v.max()) + 41, height)
    crop = dlo_mask[v0:v1, u0:u1]
    # A zero border around the box (np.pad's costs ~20 us more).
    box = np.zeros((crop.shape[0] + 2, crop.shape[1] + 2), crop.dtype)
    box[1:-1, 1:-1] = crop
    distance = cv2.distanceTransform(box, cv2.DIST_L2, 3)
    # Points off the frame to the box's border (np.clip's checks cost more).
    u = np.minimum(np.maximum(u - (u0 - 1), 0), box.shape[1] - 1)
    v = np.minimum(np.maximum(v - (v0 - 1), 0), box.shape[0] - 1)
    return distance[v, u]
