"""`dlo-drake vfp-setup`: a starting VFP.yaml from one frame of a new camera.

    dlo-drake vfp-setup IMAGE [--out VFP.yaml] [--debug-image SETUP.png] [--num-points N]

Finds the marker candidates (compact saturated blobs) and the cable/table contrast next to
the best one (`dlo_drake.perception.vfp_setup`), writes their VfpConfig fields to VFP.yaml
(for `vfp --config`, `camera-shapes --config` and a scenario's `shape_source.vfp`), draws what
it found, and tries the VFP with it on the frame. Exit 0 when the VFP then finds the cable,
1 when it does not (the file is still written: read the notes), 2 for a bad argument.
"""

import sys
from pathlib import Path

import yaml


def add_parser(commands) -> None:
    """Add the `vfp-setup` subparser to `commands`."""
    parser = commands.add_parser("vfp-setup", help="a starting VFP.yaml from one frame")
    parser.add_argument("image", type=Path, help="a top-view frame: the marked tool, the cable")
    parser.add_argument("--out", type=Path, default=Path("VFP.yaml"), help="the YAML to write")
    parser.add_argument("--debug-image", type=Path, help="draw what was found here (PNG)")
    parser.add_argument("--num-points", type=int, default=10, help="N for the trial run")
    parser.set_defaults(func=run)


def run(args) -> int:
    """Write the VFP.yaml; 0 if the VFP finds the cable with it, 1 if not (a user mistake
    raises a UserError: exit 2)."""
    from dlo_drake.perception import vfp
    from dlo_drake.perception.vfp_io import read_image, write_image
    from dlo_drake.perception.vfp_setup import draw_setup, suggest_vfp_config

    if args.num_points < 2:
        raise vfp.VfpInputError(f"--num-points must be at least 2, got {args.num_points}")
    image = read_image(args.image, "image")
    setup = suggest_vfp_config(image)
    fields = {
        "marker_hsv_ranges": setup.config.marker_hsv_ranges,
        "table_contrast": setup.config.table_contrast,
        "table_contrast_low": setup.config.table_contrast_low,
    }
    header = (
        f"# VfpConfig fields suggested by `dlo-drake vfp-setup {args.image}`\n"
        "# (dlo_drake.perception.vfp_config; OpenCV HSV: h 0..179, s and v 0..255).\n"
    )
    notes = "".join(f"# note: {note}\n" for note in setup.notes)
    try:
        args.out.write_text(
            header + notes + yaml.safe_dump(fields, default_flow_style=None, sort_keys=False)
        )
    except OSError as error:
        raise vfp.VfpInputError(f"{args.out}: cannot write: {error.strerror}") from None
    drawing = draw_setup(image, setup)
    status = 0
    try:
        result = vfp.detect(image, args.num_points, None, setup.config)
        drawing = vfp.debug_image(drawing, result)
        found = f"the VFP finds {args.num_points} points over {result.path_length_px:.0f} px"
    except vfp.VfpError as error:
        status, found = 1, f"the VFP fails with it: {type(error).__name__}: {error}"
    if args.debug_image is not None:
        write_image(args.debug_image, drawing)
    for note in setup.notes:
        print(f"dlo-drake: note: {note}", file=sys.stderr)
    print(f"{args.out}: {len(setup.candidates)} marker candidate(s); {found}")
    return status
