"""The VFP's errors, one class per reason a frame cannot be sampled, and the frame contract."""

import numpy as np

from dlo_drake.errors import DloDrakeError, UserError


class VfpError(DloDrakeError):
    """The VFP could not sample the DLO in this image (a ValueError too, as before).

    Attributes:
        debug_image: BGR image showing what was found (masks, skeleton, points) and the reason;
            None when the frame is empty or not an image.
    """

    def __init__(self, message: str, debug_image: np.ndarray | None):
        super().__init__(message)
        self.debug_image = debug_image


class NoFrameError(VfpError):
    """An empty (0 x 0) image: no frame arrived."""


class FrameFormatError(VfpError):
    """The frame is not an (H, W, 3) BGR or (H, W, 4) BGRA uint8 image of at least 16 px."""


class BlankFrameError(VfpError):
    """A uniform frame (all black, all white, a covered lens): nothing to see."""


class NoMarkerError(VfpError):
    """No marker-coloured blob of at least `min_marker_area_px` in the image."""


class AmbiguousMarkerError(VfpError):
    """Two marker-coloured blobs of comparable size: which one is the tool is unknown.

    Attributes:
        areas_px: the two largest blobs' areas, px^2, largest first.
        centroids_px: `(2, 2)` their centroids (u, v).
    """

    def __init__(self, message: str, debug_image: np.ndarray, areas_px, centroids_px):
        super().__init__(message, debug_image)
        self.areas_px = tuple(areas_px)
        self.centroids_px = np.asarray(centroids_px, float)


class NoDloError(VfpError):
    """No cable-like region, or none starting near the marker."""


class TooFewPointsError(VfpError):
    """The visible centreline holds fewer than the N points asked for.

    Attributes:
        points_px: `(k, 2)` the k < N points that fit.
        num_found: k.
        num_points: N.
    """

    def __init__(self, message: str, debug_image: np.ndarray, points_px: np.ndarray, num_points):
        super().__init__(message, debug_image)
        self.points_px = points_px
        self.num_found = len(points_px)
        self.num_points = num_points


class DoubtfulCentrelineError(VfpError):
    """A centreline was found but may not be the cable's: points on it could be confidently
    wrong, so none are returned. A subclass says why."""


class CentrelineJumpError(DoubtfulCentrelineError):
    """The path bridges a gap onto a piece that does not look like the cable (another
    width or colour): it may have jumped to another object."""


class LeavesCableError(DoubtfulCentrelineError):
    """The cable's colour or width changes along the path: it may have left the cable onto
    the table's edge, a shadow or another object."""


class AmbiguousStartError(DoubtfulCentrelineError):
    """Two pieces of cable-like skeleton start at the marker about as close to it."""


class TouchingObjectError(DoubtfulCentrelineError):
    """A long branch leaves the path: a second cable or an object touches or crosses it."""


class VfpInputError(UserError):
    """A user-facing input problem of `vfp_command` (missing or unreadable image or mask...)."""


def check_image(image) -> np.ndarray:
    """`image` as a contiguous (H, W, 3) uint8 BGR array, else NoFrameError or
    FrameFormatError."""
    if not isinstance(image, np.ndarray):
        raise FrameFormatError(f"image_bgr must be a numpy array, got {type(image).__name__}", None)
    if image.size == 0:
        raise NoFrameError(f"no frame: the image is empty (shape {image.shape})", None)
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] not in (3, 4):
        raise FrameFormatError(
            f"image_bgr must be an (H, W, 3) uint8 BGR or (H, W, 4) BGRA image, got "
            f"{image.dtype} {image.shape}",
            None,
        )
    if min(image.shape[:2]) < 16:
        raise FrameFormatError(
            f"image_bgr is too small: {image.shape[1]}x{image.shape[0]} px (at least 16x16)",
            None,
        )
    return np.ascontiguousarray(image[:, :, :3])
