"""The VFP's files: the library side of `dlo-drake vfp` (an image, optionally a mask, in;
the points as JSON and a debug drawing out)."""

import json
from pathlib import Path

import cv2
import numpy as np

from dlo_drake.perception.vfp_config import VfpConfig
from dlo_drake.perception.vfp_errors import VfpError, VfpInputError


def vfp_command(
    image_path,
    num_points: int,
    spacing_px: float | None = None,
    calibration_path=None,
    json_out=None,
    debug_out=None,
    config: VfpConfig | None = None,
    image: np.ndarray | None = None,
    mask_path=None,
) -> dict:
    """Run the VFP on an image file: the library side of a `dlo-drake vfp` command.

    Args:
        image_path: the frame (any format cv2.imread reads: PNG, JPEG...); with `image`, only
            its name in the output and the messages (e.g. a frame source's URI).
        num_points: N >= 2.
        spacing_px: mask radius in px; None: the centreline length rule of `detect`.
        calibration_path: a `PlaneCalibration` YAML file; adds `points_m`.
        json_out: where to write the result as JSON, or None.
        debug_out: where to write the debug image (also on a VfpError, then with the error's
            diagnostic image), or None.
        config: detector settings; None for the defaults.
        image: the frame as an (H, W, 3) uint8 BGR array already read (e.g. by
            `dlo_drake.perception.frame_sources.read_frame`), or None to read `image_path`.
        mask_path: a binary cable mask image (non-zero on the cable, the frame's size) from
            another segmenter, in place of the segmentation; None: segment the frame.

    Returns:
        {"image": str, "num_points": N, "points_px": [[u, v], ...] (N x 2, px, (column, row)),
        "spacing_px": float, "marker_centroid_px": [u, v], "path_length_px": float,
        "timings": {stage: seconds}, and with a calibration "points_m": [[x, y], ...] (table m)
        and "spacing_m": the mean chord in m}.

    Raises:
        VfpInputError: the image or mask is missing or unreadable, or a bad argument.
        CalibrationError: a bad calibration file (message names file and field).
        VfpError: detection failed (NoMarkerError, NoDloError, TooFewPointsError...).
    """
    from dlo_drake.perception.calibration import PlaneCalibration
    from dlo_drake.perception.vfp import debug_image, detect

    path = str(image_path)
    if image is None:
        image = read_image(path, "image")
    mask = None
    if mask_path is not None:
        mask = read_image(mask_path, "mask", cv2.IMREAD_GRAYSCALE)
        if mask.shape[:2] != image.shape[:2]:
            raise VfpInputError(
                f"{mask_path}: the mask is {mask.shape[1]}x{mask.shape[0]} px, the image "
                f"{image.shape[1]}x{image.shape[0]} px"
            )
        if not mask.any():
            raise VfpInputError(f"{mask_path}: the mask is empty (no non-zero pixel)")
    calibration = None if calibration_path is None else PlaneCalibration.load(calibration_path)
    try:
        result = detect(image, num_points, spacing_px, config, dlo_mask=mask)
    except VfpError as error:
        if debug_out is not None and error.debug_image is not None:
            write_image(debug_out, error.debug_image)
        raise
    except ValueError as error:  # detect's bad arguments (N, spacing)
        raise VfpInputError(f"{path}: {error}") from None
    output = {
        "image": path,
        "num_points": int(num_points),
        "points_px": result.points_px.tolist(),
        "spacing_px": result.spacing_px,
        "marker_centroid_px": result.marker_centroid_px.tolist(),
        "path_length_px": result.path_length_px,
        "timings": result.timings,
    }
    if calibration is not None:
        points_m = calibration.to_metres(result.points_px)
        output["points_m"] = points_m.tolist()
        output["spacing_m"] = float(np.linalg.norm(np.diff(points_m, axis=0), axis=1).mean())
    if json_out is not None:
        try:
            Path(json_out).write_text(json.dumps(output, indent=2) + "\n")
        except OSError as error:
            raise VfpInputError(f"{json_out}: cannot write the JSON output: {error}") from None
    if debug_out is not None:
        write_image(debug_out, debug_image(image, result))
    return output


def read_image(path, what: str, flags: int = cv2.IMREAD_COLOR) -> np.ndarray:
    """cv2.imread that raises VfpInputError (naming the file and `what` it should be)."""
    if not Path(path).is_file():
        raise VfpInputError(f"{path}: no such {what} file")
    image = cv2.imread(str(path), flags)
    if image is None:
        raise VfpInputError(f"{path}: cannot read the file as an {what} image")
    return image


def write_image(path, image: np.ndarray) -> None:
    """cv2.imwrite that raises VfpInputError instead of returning False."""
    try:
        ok = cv2.imwrite(str(path), image)
    except cv2.error as error:
        raise VfpInputError(f"{path}: cannot write the debug image: {error}") from None
    if not ok:
        raise VfpInputError(f"{path}: cannot write the debug image (unknown extension?)")
