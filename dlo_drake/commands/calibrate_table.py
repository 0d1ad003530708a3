"""`dlo-drake calibrate-table`: the table-plane calibration (pixels <-> metres) from one frame.

    dlo-drake calibrate-table IMAGE --checkerboard 7x5 --square 0.03 [--origin X,Y] --out CAL.yaml
    dlo-drake calibrate-table IMAGE --points POINTS.yaml --out CAL.yaml

With a chessboard lying flat on the table (inner corners COLSxROWS, squares of side M metres;
`PlaneCalibration.from_checkerboard` says which corner is the origin), or with four or more
known table points: a YAML list of `[x_m, y_m, u_px, v_px]` rows (`PlaneCalibration.
from_point_pairs`, least squares). Writes the calibration YAML that `vfp --calibration` and
`camera-shapes --calibration` read, and prints its RMS reprojection error in px.
"""

from pathlib import Path

import numpy as np
import yaml

from dlo_drake.errors import UserError


class CalibrateTableError(UserError):
    """A bad argument or input file of `calibrate-table`; exits 2."""


def add_parser(commands) -> None:
    """Add the `calibrate-table` subparser to `commands`."""
    parser = commands.add_parser(
        "calibrate-table", help="write the table-plane calibration from a frame"
    )
    parser.add_argument("image", type=Path, help="a frame of the table (PNG, JPEG...)")
    how = parser.add_mutually_exclusive_group(required=True)
    how.add_argument("--checkerboard", help="COLSxROWS inner corners of a chessboard, e.g. 7x5")
    how.add_argument("--points", type=Path, help="YAML list of [x_m, y_m, u_px, v_px] rows")
    parser.add_argument("--square", type=float, help="the chessboard's square side, m")
    parser.add_argument("--origin", default="0,0", help="X,Y in m of the board's origin corner")
    parser.add_argument("--out", type=Path, required=True, help="the calibration YAML to write")
    parser.set_defaults(func=run)


def run(args) -> int:
    """Write the calibration; 0 (a user mistake raises CalibrateTableError: exit 2)."""
    calibration = _calibrate(args)
    try:
        calibration.save(args.out)
    except OSError as error:
        raise CalibrateTableError(f"{args.out}: cannot write: {error.strerror}") from None
    rms = calibration.rms_reprojection_px
    print(f"{args.out}: RMS reprojection error {rms:.3f} px" if rms is not None else args.out)
    return 0


def _calibrate(args):
    from dlo_drake.perception.calibration import CalibrationError, PlaneCalibration
    from dlo_drake.perception.vfp_io import read_image

    image = read_image(args.image, "image")
    size = (image.shape[1], image.shape[0])
    if args.checkerboard is not None:
        try:
            columns, rows = (int(n) for n in args.checkerboard.lower().split("x"))
        except ValueError:
            raise CalibrateTableError(
                f"--checkerboard must be COLSxROWS inner corners (e.g. 7x5), got "
                f"{args.checkerboard!r}"
            ) from None
        if args.square is None or not args.square > 0:
            raise CalibrateTableError("--checkerboard needs --square, the square's side in m > 0")
        try:
            origin = tuple(float(v) for v in args.origin.split(","))
        except ValueError:
            origin = ()
        if len(origin) != 2:
            raise CalibrateTableError(f"--origin must be X,Y in m, got {args.origin!r}")
        try:
            calibration = PlaneCalibration.from_checkerboard(
                image, (columns, rows), args.square, origin
            )
        except CalibrationError as error:
            raise CalibrateTableError(f"{args.image}: {error}") from None
        return calibration
    try:
        rows = yaml.safe_load(args.points.read_text())
    except OSError as error:
        raise CalibrateTableError(f"{args.points}: cannot read: {error.strerror}") from None
    except yaml.YAMLError as error:
        raise CalibrateTableError(f"{args.points}: not valid YAML: {error}") from None
    try:
        table = np.array(rows, dtype=float)
    except (TypeError, ValueError):
        table = np.zeros((0,))
    if table.ndim != 2 or table.shape[1] != 4 or len(table) < 4:
        raise CalibrateTableError(
            f"{args.points}: expected a list of at least 4 [x_m, y_m, u_px, v_px] rows"
        )
    try:
        return PlaneCalibration.from_point_pairs(table[:, :2], table[:, 2:], image_size=size)
    except CalibrationError as error:
        raise CalibrateTableError(f"{args.points}: {error}") from None
