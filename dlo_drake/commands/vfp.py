"""`dlo-drake vfp (IMAGE | --source URI) --num-points N [--spacing-px S | --calibration FILE]
[--json OUT] [--debug-image OUT.png] [--config VFP.yaml] [--mask MASK.png]`: the N virtual
feature points of one top-view frame (exit 2 when it gives none, with the reason)."""

import json
from pathlib import Path

from dlo_drake.errors import UserError


def add_parser(commands) -> None:
    parser = commands.add_parser("vfp", help="virtual feature points of a top-view image")
    parser.add_argument(
        "image", type=Path, nargs="?", help="a top-view image (the marked tool, the DLO)"
    )
    parser.add_argument(
        "--source",
        help="instead of IMAGE, one frame from a frame source: video:0, video:FILE, "
        "folder:DIR, lcm:CHANNEL, realsense[:SERIAL]",
    )
    parser.add_argument("--lcm-url", help="the LCM URL of an lcm: source (default: Drake's)")
    parser.add_argument(
        "--timeout", type=float, default=5.0, help="s to wait for a live source's frame"
    )
    parser.add_argument("--num-points", type=int, required=True, help="N, the number of points")
    spacing = parser.add_mutually_exclusive_group()
    spacing.add_argument("--spacing-px", type=float, help="the points' spacing in pixels")
    spacing.add_argument("--calibration", type=Path, help="a plane calibration YAML")
    parser.add_argument("--json", type=Path, help="write the points as JSON here")
    parser.add_argument("--debug-image", type=Path, help="write the annotated image here")
    parser.add_argument("--config", type=Path, help="a VFP.yaml of VfpConfig fields")
    parser.add_argument(
        "--mask", type=Path, help="a binary cable mask in place of the segmentation"
    )
    parser.set_defaults(func=run)


def run(args) -> int:
    from dlo_drake.perception.vfp import VfpError, load_vfp_config, vfp_command

    if args.num_points < 2:
        raise UserError(f"--num-points must be at least 2, got {args.num_points}")
    if (args.image is None) == (args.source is None):
        raise UserError("vfp needs an IMAGE or --source URI (one of them)")
    if not args.timeout > 0:
        raise UserError(f"--timeout must be a number of seconds > 0, got {args.timeout}")
    config = None if args.config is None else load_vfp_config(args.config)
    try:
        image = None
        if args.source is not None:
            from dlo_drake.perception.frame_sources import open_frame_source, read_frame

            # One frame, read at once: a playback source's first, a live one's newest.
            with open_frame_source(
                args.source, period=1.0, max_age=1.0, lcm_url=args.lcm_url
            ) as source:
                image = read_frame(source, args.timeout)
        result = vfp_command(
            args.image or args.source,
            args.num_points,
            spacing_px=args.spacing_px,
            calibration_path=args.calibration,
            json_out=args.json,
            debug_out=args.debug_image,
            config=config,
            image=image,
            mask_path=args.mask,
        )
    except VfpError as error:  # The image gives no points: reported as a mistake about it.
        raise UserError(str(error)) from None
    print(json.dumps({key: result[key] for key in ("points_px", "spacing_px")}))
    return 0
