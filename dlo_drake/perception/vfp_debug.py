"""Drawings of the VFP's work over the frame: the diagnostic images of results and errors."""

import cv2
import numpy as np

from dlo_drake.perception.vfp_errors import check_image


def canvas(
    image,
    *,
    marker_mask=None,
    dlo_mask=None,
    skeleton_px=None,
    path_px=None,
    points_px=None,
    spacing_px=None,
    marker_centroid_px=None,
    message=None,
) -> np.ndarray:
    """The frame with whatever was found drawn over it (BGR uint8)."""
    drawn = image.copy()
    if dlo_mask is not None:
        on = dlo_mask > 0
        drawn[on] = (0.5 * drawn[on] + 0.5 * np.array([60, 200, 60])).astype(np.uint8)
    if marker_mask is not None:
        on = marker_mask > 0
        drawn[on] = (0.4 * drawn[on] + 0.6 * np.array([255, 60, 255])).astype(np.uint8)
    if skeleton_px is not None and len(skeleton_px):
        drawn[skeleton_px[:, 1], skeleton_px[:, 0]] = (0, 255, 255)
    if path_px is not None and len(path_px) > 1:
        path = [np.round(path_px * 16).astype(np.int32)]
        cv2.polylines(drawn, path, False, (0, 140, 255), 1, cv2.LINE_AA, shift=4)
    if marker_centroid_px is not None:
        centre = tuple(int(round(c)) for c in marker_centroid_px)
        cv2.drawMarker(drawn, centre, (255, 255, 255), cv2.MARKER_CROSS, 12, 2)
    if points_px is not None:
        for k, point in enumerate(points_px):
            centre = tuple(int(round(c * 16)) for c in point)
            if spacing_px is not None and k < len(points_px):
                radius = int(round(spacing_px * 16))
                cv2.circle(drawn, centre, radius, (255, 255, 0), 1, cv2.LINE_AA, shift=4)
            cv2.circle(drawn, centre, 4 * 16, (0, 0, 255), -1, cv2.LINE_AA, shift=4)
            label = (int(round(point[0])) + 6, int(round(point[1])) - 6)
            cv2.putText(drawn, str(k + 1), label, cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 3)
            cv2.putText(
                drawn, str(k + 1), label, cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1
            )
    if message:
        cv2.rectangle(drawn, (0, 0), (drawn.shape[1], 22), (0, 0, 0), -1)
        cv2.putText(drawn, message, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 255), 1)
    return drawn


def debug_image(image_bgr: np.ndarray, result, message: str | None = None) -> np.ndarray:
    """The frame with the VFP's work (a `VfpResult`) drawn over it, as a BGR uint8 image.

    Cable mask green, marker magenta, skeleton pixels yellow, the ordered centreline orange,
    each point's mask circle cyan, the points red and numbered from 1, the marker centroid a
    white cross; `message`, if given, in a banner at the top.
    """
    image = check_image(image_bgr)
    return canvas(
        image,
        marker_mask=result.marker_mask,
        dlo_mask=result.dlo_mask,
        skeleton_px=result.skeleton_px,
        path_px=result.path_px,
        points_px=result.points_px,
        spacing_px=result.spacing_px,
        marker_centroid_px=result.marker_centroid_px,
        message=message,
    )
