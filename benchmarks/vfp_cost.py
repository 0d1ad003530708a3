"""Cost and accuracy of the VFP per frame: OpenCV Guo-Hall thinning vs scikit-image skeletonize.

Renders synthetic top-view frames (dlo_drake/testing.py: shapes U, S, L, M, clean and
with noise sigma 5) at 640x480 and 1280x720, and at 640x480 "busy" ones (a light gradient, a
shadow band, the table's dark edge along the bottom, a dark blob and a marker-coloured one off
the cable: what a real table shows, which a plain table lets the segmentation skip), runs
`dlo_drake.perception.vfp.detect` on each many times and prints the median and 99th
percentile of the whole call and of each stage, and the point error against the rendered
truth. Pipelines, side by side on the same frames:

- guo_hall: the default (the table segmentation; cv2.ximgproc.thinning's THINNING_GUOHALL,
  pixel for pixel, each mask piece on its own: `vfp_thinning`);
- background: the same with the grey "background" segmentation (a dark cable);
- zhang_suen: the same with Zhang-Suen (OpenCV's, pixel for pixel);
- skimage: the same pipeline with its thinning swapped for skimage.morphology.skeletonize
  (also per piece).

The pipelines run interleaved, call by call, on one OpenCV thread. With `--photos DIR` (a
folder of annotated photos in vfp_real.py's format) also on real frames: each photo's first
case, its marker painted as vfp_real.py paints it, spacing free, the default pipeline beside
the scikit-image one (the point error against the annotated centreline; a raised `VfpError`
is counted, its call not timed).

    .venv/bin/python benchmarks/vfp_cost.py [--repeats 30] [--photos DIR] [--json OUT]
        (scikit-image: .[bench])
"""

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import cv2
import numpy as np
import vfp_real
from skimage.morphology import skeletonize

from dlo_drake.perception import vfp, vfp_path
from dlo_drake.testing import Camera, Scene, render

SIZES = {
    "640x480": dict(camera=Camera((640, 480), 700.0), cable_width_px=7.0, marker_radius_px=12.0),
    "1280x720": dict(camera=Camera((1280, 720), 1100.0), cable_width_px=9.0, marker_radius_px=18.0),
    "640x480_busy": dict(
        camera=Camera((640, 480), 700.0),
        cable_width_px=7.0,
        marker_radius_px=12.0,
        gradient=0.3,
        shadow=0.3,
        table_edge_px=12.0,
        distractors=True,
    ),
}
NUM_POINTS = 10


def skimage_thin(pieces, config):
    """vfp_path.thin with skimage.morphology.skeletonize in place of cv2.ximgproc.thinning."""
    pixels, area = [], 0
    for (rows, cols), piece in pieces:
        vs, us = np.nonzero(skeletonize(np.pad(piece, 1)))
        pixels.append(np.column_stack([us - 1 + cols.start, vs - 1 + rows.start]))
        area += int(np.count_nonzero(piece))
    pixels = np.concatenate(pixels)
    return pixels, max(0.5 * area / len(pixels), 1.0)


def frames(size):
    out = []
    for family in "USLM":
        for noise in (0.0, 5.0):
            frame = render(Scene(family=family, noise_sigma=noise, seed=1, **SIZES[size]))
            out.append((frame, frame.nominal_spacing(NUM_POINTS)))
    return out


CONFIGS = {
    "guo_hall": vfp.VfpConfig(),
    "background": vfp.VfpConfig(threshold_method="background"),
    "zhang_suen": vfp.VfpConfig(thinning="zhang_suen"),
    "skimage": vfp.VfpConfig(),
}


def detect(pipeline, frame, spacing, marker_ranges=None):
    """One call of `pipeline` on `frame` (a rendered frame or an image), with the marker's
    `marker_ranges` (HSV) when given."""
    original = vfp_path.thin
    if pipeline == "skimage":
        vfp_path.thin = skimage_thin
    config = CONFIGS[pipeline]
    if marker_ranges is not None:
        config = dataclasses.replace(config, marker_hsv_ranges=marker_ranges)
    image = frame if isinstance(frame, np.ndarray) else frame.image
    try:
        return vfp.detect(image, NUM_POINTS, spacing, config)
    finally:
        vfp_path.thin = original


def run(size, repeats):
    """{pipeline: (per-call stage timings, per-frame mean and max px error)}, the pipelines
    interleaved call by call on the same frames (so load changes hit them alike)."""
    timings = {pipeline: [] for pipeline in PIPELINES}
    errors = {pipeline: [] for pipeline in PIPELINES}
    for frame, spacing in frames(size):
        truth = frame.truth_points(NUM_POINTS, spacing)
        for pipeline in PIPELINES:  # Warm-up.
            detect(pipeline, frame, spacing)
        for _ in range(repeats):
            for pipeline in PIPELINES:
                result = detect(pipeline, frame, spacing)
                timings[pipeline].append(result.timings)
        for pipeline in PIPELINES:
            error = np.linalg.norm(detect(pipeline, frame, spacing).points_px - truth, axis=1)
            errors[pipeline].append((error.mean(), error.max()))
    return {p: (timings[p], np.array(errors[p])) for p in PIPELINES}


def run_photos(folder: Path, repeats: int):
    """`run`'s result on real photos (`vfp_real.first_cases`), the pipelines of
    `PHOTO_PIPELINES` interleaved call by call, spacing free; the error is each point's
    distance to the annotated centreline. Also {pipeline: the number of frames it raised a
    `VfpError` on} (those are not timed)."""
    timings = {pipeline: [] for pipeline in PHOTO_PIPELINES}
    errors = {pipeline: [] for pipeline in PHOTO_PIPELINES}
    raised = dict.fromkeys(PHOTO_PIPELINES, 0)
    for image, polyline, ranges in vfp_real.first_cases(folder):
        returned = []
        for pipeline in PHOTO_PIPELINES:
            try:
                result = detect(pipeline, image, None, ranges)  # Warm-up, and the points.
            except vfp.VfpError:
                raised[pipeline] += 1
                continue
            distance = vfp_real.polyline_distance(result.points_px, polyline)
            errors[pipeline].append((distance.mean(), distance.max()))
            returned.append(pipeline)
        for _ in range(repeats):
            for pipeline in returned:
                timings[pipeline].append(detect(pipeline, image, None, ranges).timings)
    measured = {p: (timings[p], np.array(errors[p]).reshape(-1, 2)) for p in PHOTO_PIPELINES}
    return measured, raised


STAGES = ("marker", "segmentation", "thinning", "path", "sampling", "total")
PIPELINES = ("guo_hall", "background", "zhang_suen", "skimage")
# On real photos: the default and the scikit-image pipeline (the grey "background" one finds
# no coloured or light cable).
PHOTO_PIPELINES = ("guo_hall", "skimage")


def measure(repeats: int, photos: Path | None = None) -> dict:
    """{size: {pipeline: {"ms": {stage: [median, p99]}, "error_px": [mean, max]}}} over the
    8 frames of each size, `repeats` calls each, on one OpenCV thread (one core; the previous
    setting is restored); plus the OpenCV version and threads. With `photos`, also
    "photos FOLDER" (`run_photos`), with "frames" and "raised" per pipeline."""
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        return _measure(repeats, photos)
    finally:
        cv2.setNumThreads(threads)


def _measure(repeats: int, photos: Path | None) -> dict:
    results = {"opencv": cv2.__version__, "threads": cv2.getNumThreads(), "repeats": repeats}
    for size in SIZES:
        results[size] = _summary(run(size, repeats), PIPELINES)
    if photos is not None:
        measured, raised = run_photos(photos, repeats)
        results[f"photos {photos.name}"] = _summary(measured, PHOTO_PIPELINES)
        for pipeline in PHOTO_PIPELINES:
            row = results[f"photos {photos.name}"][pipeline]
            row["frames"] = len(measured[pipeline][1])
            row["raised"] = raised[pipeline]
    return results


def _summary(measured: dict, pipelines) -> dict:
    """{pipeline: {"ms": {stage: [median, p99]}, "error_px": [mean, max]}} of `run`'s result."""
    summary = {}
    for pipeline in pipelines:
        timings, errors = measured[pipeline]
        summary[pipeline] = {
            "ms": {
                stage: [
                    float(np.median([t[stage] for t in timings]) * 1e3),
                    float(np.percentile([t[stage] for t in timings], 99) * 1e3),
                ]
                for stage in STAGES
            },
            "error_px": [float(errors[:, 0].mean()), float(errors[:, 1].max())],
        }
    return summary


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30, help="calls per frame (8 frames)")
    parser.add_argument("--photos", type=Path, help="also a folder of annotated photos")
    parser.add_argument("--json", type=Path, help="write the results here")
    args = parser.parse_args()
    if args.photos is not None and not vfp_real.first_cases(args.photos):
        sys.exit(f"vfp_cost.py: --photos {args.photos}: no annotated photo with a case there")
    results = measure(args.repeats, args.photos)
    sets = [(size, PIPELINES) for size in SIZES]
    if args.photos is not None:
        sets.append((f"photos {args.photos.name}", PHOTO_PIPELINES))
    for name, _ in sets:
        median_ms = results[name]["guo_hall"]["ms"]["total"][0]
        results[name]["frames_per_s"] = 1e3 / median_ms
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=2) + "\n")
    print(f"OpenCV {results['opencv']}, {results['threads']} threads")
    for name, pipelines in sets:
        print(f"\n{name}: ms per frame, median / p99 ({args.repeats} calls a frame)")
        print(f"{'pipeline':<11}" + "".join(f"{s:>16}" for s in STAGES) + "   err mean/max px")
        for pipeline in pipelines:
            row = results[name][pipeline]
            cells = [f"{row['ms'][stage][0]:7.2f} /{row['ms'][stage][1]:6.2f}" for stage in STAGES]
            error = row["error_px"]
            print(
                f"{pipeline:<11}"
                + "".join(f"{c:>16}" for c in cells)
                + f"   {error[0]:.3f} / {error[1]:.3f}"
            )


if __name__ == "__main__":
    main()
