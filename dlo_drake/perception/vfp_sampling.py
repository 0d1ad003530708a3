"""Along a path: its arc length and normals, an image's colours and a mask's pixels at
sub-pixel (u, v) points."""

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


def arc_length(path: np.ndarray) -> np.ndarray:
    """(M,) the arc length, px, from the first of the (M, 2) (u, v) `path` points to each."""
    # Per coordinate (numpy's np.linalg.norm over a last axis of 2 costs more than the sum),
    # the same sums as it.
    du, dv = path[1:, 0] - path[:-1, 0], path[1:, 1] - path[:-1, 1]
    return np.cumsum(np.concatenate([[0.0], np.sqrt(du * du + dv * dv)]))


def unit_normals(path: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) components, each (M,), of the unit normals of the (M >= 2, 2) `path`: the
    tangents (np.gradient's: central differences, one-sided at the ends) turned by +90 degrees."""
    tangent = np.empty(path.shape)
    tangent[1:-1] = (path[2:] - path[:-2]) / 2.0
    tangent[0], tangent[-1] = path[1] - path[0], path[-1] - path[-2]
    tu, tv = tangent[:, 0], tangent[:, 1]
    norm = np.maximum(np.sqrt(tu * tu + tv * tv), 1e-12)
    return -tv / norm, tu / norm
