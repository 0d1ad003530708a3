"""The VFP on annotated real photographs: success rate, errors and cost per stage.

Runs the protocol of a folder of annotated top-view photographs (`NNNNN.jpg`, `NNNNN.txt`:
line K is `k u0 v0 ... u(k-1) v(k-1)`, cable K's centreline in px from one end to the other;
`NNNNN_mask_K.png`: its binary mask):

- cases: every cable with k >= 3 points and an annotated length >= 150 px whose mask does not
  touch the border and lies more than 15 px from every other cable's mask; each end in turn;
- the marked tool: a filled disc of radius 12 px centred 4 px beyond the end (along the end's
  tangent, away from the cable), of the palette colour the photo shows least (then the one
  farthest in hue from the cable's);
  the VFP's `marker_hsv_ranges` is told that colour;
- modes: cluttered (the photo as it is) and clean (the other cables' masks, dilated by 3 px,
  inpainted with the table: `cv2.inpaint`, Telea, radius 5); with `--mask`, the annotated
  masks (all cables' in cluttered mode, the cable's own in clean mode) replace the
  segmentation;
- N = 10 points, spacing free. Good: N points, mean distance to the annotated polyline
  <= 2.5 px, max <= 6 px, point N within 12 px of the far end. Confidently wrong: points
  returned with a max distance > 15 px (a raised `VfpError` is a miss, not wrong).
- the rates are also given over the even- and over the odd-numbered photos: develop on one
  half, check on the other.
- each miss has a kind: "error" (a raised `VfpError`), "wrong" (confidently wrong),
  "interior" (points 1 to N-1 off the cable), "short" (point N before the annotated far end),
  "beyond_annotated_end" (point N past the annotated end but not past the cable's visible
  tip, + 3 px, or the cable runs on out of the frame), "beyond_visible_end" (past that).
- the annotation's end offset, measured in the photo independently of the VFP: how far the
  cable's visible tip lies beyond each annotated end, along the end's tangent (where the
  colour's difference from the table, `table_contrast`, falls to half its median over the
  10 px inside the end), in px and in cable widths (mask area / annotated length); median and
  10th / 90th percentiles over the cases' far ends (clean mode) whose tip is in the frame;
  there also how far the annotated masks reach beyond the annotated end (median), and the
  annotations' own bound (`inset_ceiling`): the largest share of those ends that point N placed
  at one inset inside the visible tip, the same for every end, could score good, beside the
  run's good rate on them, and the clean good rate that bound allows (every other case good).
- the time per stage: the median over the cases of each stage of `vfp.detect` (its
  `timings`), on one OpenCV thread (one core).

    .venv/bin/python benchmarks/vfp_real.py DIR [--out OUT.json] [--sheet MISSES.png] [--mask]
        [--config VFP.yaml]
"""

import argparse
import colorsys
import json
import time
from pathlib import Path

import cv2
import numpy as np

from dlo_drake.perception import vfp
from dlo_drake.perception.vfp_config import load_vfp_config
from dlo_drake.perception.vfp_segmentation import table_contrast, table_estimate

NUM_POINTS = 10
# Good: the points' mean and max distance to the annotated polyline and point N's to its far
# end at most these, px.
GOOD_MEAN_PX, GOOD_MAX_PX, GOOD_FAR_PX = 2.5, 6.0, 12.0
MARKER_RADIUS_PX = 12
MARKER_BEYOND_PX = 4.0
# Saturated marker colours (BGR) the protocol may paint, by OpenCV hue.
MARKER_COLOURS = {
    "magenta": (255, 0, 255),
    "green": (0, 255, 0),
    "red": (0, 0, 255),
    "blue": (255, 0, 0),
    "cyan": (255, 255, 0),
    "yellow": (0, 255, 255),
}


def load_cables(image_path: Path):
    """[(polyline (k, 2) px, mask (H, W) bool)] of every annotated cable of one photo."""
    lines = image_path.with_suffix(".txt").read_text().split("\n")
    cables = []
    for k, line in enumerate(line for line in lines if line.strip()):
        values = [float(v) for v in line.split()]
        points = np.array(values[1:], float).reshape(-1, 2)
        mask = cv2.imread(str(image_path.with_name(f"{image_path.stem}_mask_{k}.png")), 0)
        cables.append((points, mask > 127))
    return cables


def cases(cables):
    """Indices of the cables the protocol measures."""
    out = []
    for k, (points, mask) in enumerate(cables):
        length = np.linalg.norm(np.diff(points, axis=0), axis=1).sum()
        border = mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any()
        if len(points) < 3 or length < 150 or border:
            continue
        others = np.zeros(mask.shape, np.uint8)
        for j, (_, other) in enumerate(cables):
            if j != k:
                others[other] = 255
        if others.any():
            distance = cv2.distanceTransform(255 - others, cv2.DIST_L2, 5)
            if distance[mask].min() <= 15:
                continue
        out.append(k)
    return out


def polyline_distance(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance of each point to the polyline, px."""
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    t = np.einsum("pkj,kj->pk", points[:, None] - a[None], ab) / np.maximum(
        np.einsum("kj,kj->k", ab, ab), 1e-12
    )
    closest = a[None] + np.clip(t, 0, 1)[..., None] * ab[None]
    return np.linalg.norm(points[:, None] - closest, axis=2).min(axis=1)


def marker_colour(image, mask):
    """(name, BGR) of the marker colour: of the palette, the one whose hue the frame's
    saturated pixels show least (an experimenter marks the tool with a colour found nowhere
    else), then the farthest in hue from the cable's median colour."""
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
    saturated = hsv[(hsv[:, :, 1] > 120) & (hsv[:, :, 2] > 70)][:, 0].astype(float)
    cable = hsv[mask]
    cable_hue = float(np.median(cable[:, 0])) if np.median(cable[:, 1]) > 60 else None

    def hue_of(bgr):
        return colorsys.rgb_to_hsv(*(c / 255 for c in bgr[::-1]))[0] * 180

    def separation(a, b):
        d = np.abs(a - b) % 180
        return np.minimum(d, 180 - d)

    def score(name):
        hue = hue_of(MARKER_COLOURS[name])
        present = int(np.count_nonzero(separation(saturated, hue) <= 10))
        apart = 90.0 if cable_hue is None else float(separation(np.array(hue), cable_hue))
        return (-present, apart)

    name = max(MARKER_COLOURS, key=score)
    return name, MARKER_COLOURS[name]


def marker_ranges(bgr) -> list[list[int]]:
    """OpenCV HSV ranges around a painted colour (hue +-6, s and v >= 180)."""
    h = int(cv2.cvtColor(np.uint8([[bgr]]), cv2.COLOR_BGR2HSV)[0, 0, 0])
    lo, hi = h - 6, h + 6
    if lo < 0:
        return [[0, 180, 180, hi, 255, 255], [180 + lo, 180, 180, 179, 255, 255]]
    if hi > 179:
        return [[lo, 180, 180, 179, 255, 255], [0, 180, 180, hi - 180, 255, 255]]
    return [[lo, 180, 180, hi, 255, 255]]


def _photo_number(name: str) -> int:
    """The number in a photo's file name (`00007.jpg`: 7), or 0 without one."""
    digits = "".join(c for c in Path(name).stem if c.isdigit())
    return int(digits) if digits else 0


def end_tangent(line: np.ndarray, back_px: float = 10.0) -> np.ndarray:
    """The unit tangent at the polyline's last point, out of the cable: from its first vertex
    at least `back_px` of arc before it (the last vertex when the line is shorter)."""
    reverse = line[::-1]
    arc = np.cumsum(np.linalg.norm(np.diff(reverse, axis=0), axis=1))
    before = reverse[min(int(np.searchsorted(arc, back_px)) + 1, len(reverse) - 1)]
    tangent = line[-1] - before
    return tangent / np.linalg.norm(tangent)


def tip_beyond_end(image, line: np.ndarray, config) -> float | None:
    """How far, px, the cable's visible tip lies beyond the annotated end `line[-1]` along
    its tangent: where `table_contrast` falls to half its median over the 10 px inside the
    end (searched from 2 px inside it, 0.5 px steps, to 40 px beyond); None if it never
    does within the frame."""
    contrast = table_contrast(image, table_estimate(image, config.background_kernel_px), config)
    steps = np.arange(-10.0, 40.0, 0.5)
    points = line[-1] + steps[:, None] * end_tangent(line)
    values = cv2.remap(
        contrast, points[:, 0].astype(np.float32)[None], points[:, 1].astype(np.float32)[None],
        cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE,
    )[0]  # fmt: skip
    below = np.flatnonzero((steps >= -2.0) & (values < 0.5 * np.median(values[steps < 0])))
    height, width = contrast.shape
    outside = np.flatnonzero(
        (points[:, 0] < 0) | (points[:, 1] < 0) | (points[:, 0] > width - 1)
        | (points[:, 1] > height - 1)
    )  # fmt: skip
    if below.size == 0 or (outside.size and outside[0] <= below[0]):
        return None  # No tip in view: the cable runs out of the frame.
    return float(steps[below[0]])


def mask_end_beyond_end(line: np.ndarray, mask: np.ndarray, width: float) -> float:
    """How far, px, the annotated `mask` (bool (H, W)) reaches beyond the annotated end
    `line[-1]` along its tangent, within half the cable's `width` (+ 1 px) of that line."""
    tangent = end_tangent(line)
    rows, cols = np.nonzero(mask)
    offsets = np.column_stack([cols, rows]) - line[-1]
    along = offsets @ tangent
    across = np.abs(offsets @ np.array([-tangent[1], tangent[0]]))
    return float(along[across <= 0.5 * width + 1.0].max())


def inset_ceiling(offsets: np.ndarray, widths: np.ndarray) -> dict:
    """What placing point N at one inset inside the visible tip, the same for every end, could
    score at best against annotated ends `offsets` px inside their tips (`tip_beyond_end`;
    cable `widths` px): point N at x px inside the tip is `offset - x` past the annotated end,
    good for point N when that is at most `GOOD_MAX_PX` (its distance to the polyline) and at
    least `-GOOD_FAR_PX` (its distance to the far end), the path being exact otherwise. The
    largest share of the ends over insets in px (0 to 40, 0.25 px steps) and in widths (0 to 6,
    0.05 steps), with the best inset of each; the annotations' scatter alone bounds it."""
    best = {}
    for unit, insets, scale in (
        ("px", np.arange(0.0, 40.0 + 1e-9, 0.25), np.ones_like(widths)),
        ("widths", np.arange(0.0, 6.0 + 1e-9, 0.05), widths),
    ):
        past = offsets[None, :] - insets[:, None] * scale[None, :]
        shares = ((past <= GOOD_MAX_PX) & (past >= -GOOD_FAR_PX)).mean(axis=1)
        k = int(np.argmax(shares))
        best[f"share_{unit}"] = float(shares[k])
        best[f"inset_{unit}"] = round(float(insets[k]), 2)
    return best


def miss_kind(errors: dict, line: np.ndarray, tip_px: float | None) -> str:
    """The kind of a returned miss (see the module docstring)."""
    if errors["max_px"] > 15.0:
        return "wrong"
    if errors["mean_px"] > 2.5 or max(errors["point_px"][:-1]) > 6.0:
        return "interior"
    along = errors["point_n_along_px"]
    if along <= 0.0:
        return "short"
    if tip_px is None:  # The cable runs on out of the frame (or 40 px beyond the end).
        return "beyond_annotated_end"
    return "beyond_annotated_end" if along <= tip_px + 3.0 else "beyond_visible_end"


def paint_marker(image: np.ndarray, polyline: np.ndarray, mask: np.ndarray):
    """(a copy of `image` with the marked tool painted at `polyline`'s first end, the VFP's
    `marker_hsv_ranges` for its colour): a disc of `MARKER_RADIUS_PX` centred
    `MARKER_BEYOND_PX` beyond the end along its tangent, of `marker_colour`'s colour."""
    tangent = polyline[0] - polyline[1]
    tangent /= np.linalg.norm(tangent)
    centre = polyline[0] + MARKER_BEYOND_PX * tangent
    _name, bgr = marker_colour(image, mask)
    framed = image.copy()
    cv2.circle(
        framed, tuple(int(round(c * 16)) for c in centre), MARKER_RADIUS_PX * 16, bgr, -1,
        cv2.LINE_AA, shift=4,
    )  # fmt: skip
    return framed, marker_ranges(bgr)


def first_cases(folder: Path) -> list[tuple]:
    """[(photo with its marker painted, annotated polyline, marker HSV ranges)]: each
    annotated photo's first case, end 0, in cluttered mode (the photo as it is)."""
    out = []
    for image_path in sorted(folder.glob("*.jpg")):
        cables = load_cables(image_path)
        chosen = cases(cables)
        if chosen:
            polyline, mask = cables[chosen[0]]
            framed, ranges = paint_marker(cv2.imread(str(image_path)), polyline, mask)
            out.append((framed, polyline, ranges))
    return out


def run_case(image, polyline, mask, config, given_mask):
    """(outcome, errors dict, result or error) of one marked end."""
    framed, ranges = paint_marker(image, polyline, mask)
    config = vfp.VfpConfig(**{**vars(config), "marker_hsv_ranges": ranges})
    try:
        result = vfp.detect(framed, NUM_POINTS, None, config, dlo_mask=given_mask)
    except vfp.VfpError as error:
        return "error", {"error": type(error).__name__, "message": str(error)}, framed, error
    distance = polyline_distance(result.points_px, polyline)
    far = float(np.linalg.norm(result.points_px[-1] - polyline[-1]))
    errors = {
        "mean_px": float(distance.mean()),
        "max_px": float(distance.max()),
        "far_px": far,
        "point_px": [round(float(d), 2) for d in distance],
        # Point N along the far end's tangent from the annotated end (> 0: beyond it).
        "point_n_along_px": float((result.points_px[-1] - polyline[-1]) @ end_tangent(polyline)),
    }
    good = (
        len(result.points_px) == NUM_POINTS
        and errors["mean_px"] <= GOOD_MEAN_PX
        and errors["max_px"] <= GOOD_MAX_PX
        and far <= GOOD_FAR_PX
    )
    outcome = "good" if good else ("wrong" if errors["max_px"] > 15.0 else "miss")
    return outcome, errors, framed, result


def main():  # noqa: C901  (the benchmark protocol, step by step)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="a folder of annotated photos")
    parser.add_argument(
        "--out", type=Path, help="results JSON (default: benchmarks/vfp_real_FOLDER[_mask].json)"
    )
    parser.add_argument(
        "--sheet", type=Path, help="contact sheet PNG of the misses (default: OUT.misses.png)"
    )
    parser.add_argument("--mask", action="store_true", help="give the VFP the annotated masks")
    parser.add_argument("--config", type=Path, help="a VFP.yaml of VfpConfig fields")
    args = parser.parse_args()
    cv2.setNumThreads(1)  # The time per stage on one core, as benchmarks/vfp_cost.py's.
    config = vfp.VfpConfig() if args.config is None else load_vfp_config(args.config)
    suffix = "_mask" if args.mask else ""
    out = args.out or Path(__file__).parent / f"vfp_real_{args.folder.name}{suffix}.json"
    sheet = args.sheet or out.with_suffix(".misses.png")
    records, misses, stage_times, tips = [], [], {}, {}
    for image_path in sorted(args.folder.glob("*.jpg")):
        photo = cv2.imread(str(image_path))
        cables = load_cables(image_path)
        for k in cases(cables):
            polyline, mask = cables[k]
            others = np.zeros(mask.shape, np.uint8)
            for j, (_, other) in enumerate(cables):
                if j != k:
                    others[other] = 255
            others = cv2.dilate(others, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (7, 7)))
            clean = cv2.inpaint(photo, others, 5, cv2.INPAINT_TELEA)
            every = np.zeros(mask.shape, np.uint8)
            for _, other in cables:
                every[other] = 255
            for mode, image in (("clean", clean), ("cluttered", photo)):
                given = None
                if args.mask:
                    given = mask.astype(np.uint8) * 255 if mode == "clean" else every
                for end in (0, 1):
                    line = polyline if end == 0 else polyline[::-1]
                    clock = time.perf_counter()
                    outcome, errors, framed, result = run_case(image, line, mask, config, given)
                    elapsed = time.perf_counter() - clock
                    # The far end's visible tip beyond the annotated one, in the clean photo.
                    tip = tips.setdefault(
                        (image_path.name, k, end), tip_beyond_end(clean, line, config)
                    )
                    width = mask.sum() / np.linalg.norm(np.diff(polyline, axis=0), axis=1).sum()
                    kind = outcome
                    if outcome == "miss":
                        kind = miss_kind(errors, line, tip)
                    record = {
                        "image": image_path.name, "cable": k, "end": end, "mode": mode,
                        "outcome": outcome, "kind": kind, "seconds": elapsed,
                        "tip_beyond_end_px": tip,
                        "mask_beyond_end_px": mask_end_beyond_end(line, mask, width),
                        "width_px": float(width), **errors,
                    }  # fmt: skip
                    records.append(record)
                    if isinstance(result, vfp.VfpResult):
                        for stage, seconds in result.timings.items():
                            stage_times.setdefault(stage, []).append(seconds)
                        drawing = vfp.debug_image(framed, result)
                    else:
                        drawing = result.debug_image if result.debug_image is not None else framed
                    if outcome != "good":
                        drawing = drawing.copy()
                        cv2.polylines(
                            drawing, [np.round(line).astype(np.int32)], False, (255, 255, 255), 1
                        )
                        label = f"{image_path.stem} c{k} e{end} {mode}: {outcome}"
                        misses.append((label, errors.get("error", ""), drawing))
    defaults = vars(vfp.VfpConfig())
    summary = {
        "folder": args.folder.name,
        "mask": args.mask,
        "num_points": NUM_POINTS,
        "config": None if args.config is None else args.config.name,
        # The fields that differ from VfpConfig's defaults.
        "config_changes": {k: v for k, v in vars(config).items() if v != defaults[k]},
    }
    for mode in ("clean", "cluttered"):
        rows = [r for r in records if r["mode"] == mode]
        returned = [r for r in rows if r["outcome"] != "error"]
        good = [r for r in rows if r["outcome"] == "good"]
        summary[mode] = {
            "cases": len(rows),
            "good_rate": len(good) / max(len(rows), 1),
            "confidently_wrong_rate": sum(r["outcome"] == "wrong" for r in rows)
            / max(len(rows), 1),
            "error_rate": sum(r["outcome"] == "error" for r in rows) / max(len(rows), 1),
            "mean_px_returned": float(np.mean([r["mean_px"] for r in returned]))
            if returned
            else None,
            "max_px_returned": float(np.max([r["max_px"] for r in returned])) if returned else None,
            "mean_px_good": float(np.mean([r["mean_px"] for r in good])) if good else None,
            "max_px_good": float(np.max([r["max_px"] for r in good])) if good else None,
            "errors": sorted({r["error"] for r in rows if r["outcome"] == "error"}),
            "misses_by_kind": {
                kind: sum(r["kind"] == kind for r in rows)
                for kind in (
                    "beyond_annotated_end",
                    "beyond_visible_end",
                    "short",
                    "interior",
                    "error",
                    "wrong",
                )
            },
        }
        # The development split: tune on the even-numbered photos, check on the odd ones.
        for parity, name in ((0, "even_photos"), (1, "odd_photos")):
            part = [r for r in rows if _photo_number(r["image"]) % 2 == parity]
            summary[mode][name] = {
                "cases": len(part),
                **{
                    f"{outcome}_rate": sum(r["outcome"] == outcome for r in part)
                    / max(len(part), 1)
                    for outcome in ("good", "wrong", "error")
                },
            }
    # The annotation convention: the visible tip beyond the annotated end (clean photos).
    ends = [r for r in records if r["mode"] == "clean" and r["tip_beyond_end_px"] is not None]
    offsets = np.array([r["tip_beyond_end_px"] for r in ends])
    cable_widths = np.array([r["width_px"] for r in ends])
    widths = offsets / cable_widths
    summary["annotation_end_offset"] = {
        "ends": len(ends),
        **{
            f"{name}_{unit}": float(np.percentile(values, q)) if len(values) else None
            for unit, values in (("px", offsets), ("widths", widths))
            for name, q in (("p10", 10), ("median", 50), ("p90", 90))
        },
    }
    if ends:
        ceiling = inset_ceiling(offsets, cable_widths)
        clean_cases = summary["clean"]["cases"]
        summary["annotation_end_offset"].update(
            {
                # Where the annotated masks end: with the annotations, or at the visible tips.
                "mask_beyond_end_median_px": float(
                    np.median([r["mask_beyond_end_px"] for r in ends])
                ),
                # The annotations' own bound on a tip-placed point N, and the run's rate there.
                "inset_ceiling": ceiling,
                "good_rate_there": sum(r["outcome"] == "good" for r in ends) / len(ends),
                # The clean good rate at best: that bound there, every other case good.
                "clean_good_rate_bound": (ceiling["share_px"] * len(ends) + clean_cases - len(ends))
                / clean_cases,
            }
        )
    summary["ms_per_stage_median"] = {
        stage: float(np.median(times) * 1e3) for stage, times in stage_times.items()
    }
    summary["cases"] = records
    out.write_text(json.dumps(summary, indent=2) + "\n")
    if misses:
        tiles = []
        for label, reason, drawing in misses:
            tile = cv2.resize(drawing, (320, 240), interpolation=cv2.INTER_AREA)
            cv2.rectangle(tile, (0, 0), (320, 30), (0, 0, 0), -1)
            cv2.putText(tile, label, (4, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (255, 255, 255), 1)
            cv2.putText(tile, reason, (4, 26), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (0, 200, 255), 1)
            tiles.append(tile)
        columns = 4
        while len(tiles) % columns:
            tiles.append(np.zeros_like(tiles[0]))
        rows = [np.hstack(tiles[i : i + columns]) for i in range(0, len(tiles), columns)]
        cv2.imwrite(str(sheet), np.vstack(rows))
    for mode in ("clean", "cluttered"):
        s = summary[mode]
        print(
            f"{mode}: {s['cases']} cases, good {s['good_rate']:.1%}, confidently wrong "
            f"{s['confidently_wrong_rate']:.1%}, errors {s['error_rate']:.1%} {s['errors']}"
        )
        for name in ("even_photos", "odd_photos"):
            part = s[name]
            print(
                f"  {name}: {part['cases']} cases, good {part['good_rate']:.1%}, wrong "
                f"{part['wrong_rate']:.1%}, errors {part['error_rate']:.1%}"
            )
        print(f"  misses by kind: {s['misses_by_kind']}")
    offset = summary["annotation_end_offset"]
    if offset["ends"]:
        print(
            f"visible tip beyond the annotated end ({offset['ends']} ends): median "
            f"{offset['median_px']:.1f} px ({offset['median_widths']:.2f} widths), p10/p90 "
            f"{offset['p10_px']:.1f}/{offset['p90_px']:.1f} px"
        )
        print(
            f"  the annotated masks reach a median {offset['mask_beyond_end_median_px']:.1f} px "
            "beyond the annotated end there (they end with the annotations)"
        )
        ceiling = offset["inset_ceiling"]
        print(
            f"  one inset for every end puts point N good at best on {ceiling['share_px']:.1%} "
            f"of them ({ceiling['inset_px']:.2f} px; {ceiling['share_widths']:.1%} at "
            f"{ceiling['inset_widths']:.2f} widths); this run: {offset['good_rate_there']:.1%} "
            f"good there; the clean good rate at best {offset['clean_good_rate_bound']:.1%}"
        )
    print(f"results: {out}" + (f", misses: {sheet}" if misses else ""))


if __name__ == "__main__":
    main()
