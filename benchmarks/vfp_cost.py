"""Cost and accuracy of the VFP per frame: OpenCV Guo-Hall thinning vs scikit-image skeletonize.

Renders synthetic top-view frames (dlo_drake/testing.py: shapes U, S, L, M, clean and
with noise sigma 5) at 640x480 and 1280x720, runs `dlo_drake.perception.vfp.detect` on each
many times and prints the median and 99th percentile of the whole call and of each stage, and
the point error against the rendered truth. Pipelines, side by side on the same frames:

- guo_hall: the default (cv2.ximgproc.thinning, THINNING_GUOHALL, each mask piece in its box);
- zhang_suen: the same with cv2.ximgproc's Zhang-Suen;
- skimage: the same pipeline with its thinning swapped for skimage.morphology.skeletonize
  (also per piece).

    .venv/bin/python benchmarks/vfp_cost.py [--repeats 30]   (needs scikit-image: .[bench])
"""

import argparse

import cv2
import numpy as np
from skimage.morphology import skeletonize

from dlo_drake.perception import vfp, vfp_path
from dlo_drake.testing import Camera, Scene, render

SIZES = {
    "640x480": dict(camera=Camera((640, 480), 700.0), cable_width_px=7.0, marker_radius_px=12.0),
    "1280x720": dict(camera=Camera((1280, 720), 1100.0), cable_width_px=9.0, marker_radius_px=18.0),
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


def run(pipeline, size, repeats):
    """(per-call stage timings, per-frame mean and max px error)."""
    original = vfp_path.thin
    config = vfp.VfpConfig(thinning="zhang_suen" if pipeline == "zhang_suen" else "guo_hall")
    if pipeline == "skimage":
        vfp_path.thin = skimage_thin
    try:
        timings, errors = [], []
        for frame, spacing in frames(size):
            truth = frame.truth_points(NUM_POINTS, spacing)
            for _ in range(3):  # Warm-up.
                vfp.detect(frame.image, NUM_POINTS, spacing, config)
            for _ in range(repeats):
                result = vfp.detect(frame.image, NUM_POINTS, spacing, config)
                timings.append(result.timings)
            error = np.linalg.norm(result.points_px - truth, axis=1)
            errors.append((error.mean(), error.max()))
    finally:
        vfp_path.thin = original
    return timings, np.array(errors)


STAGES = ("marker", "segmentation", "thinning", "path", "sampling", "total")
PIPELINES = ("guo_hall", "zhang_suen", "skimage")


def measure(repeats: int) -> dict:
    """{size: {pipeline: {"ms": {stage: [median, p99]}, "error_px": [mean, max]}}} over the
    8 frames of each size, `repeats` calls each; plus the OpenCV version and threads."""
    results = {"opencv": cv2.__version__, "threads": cv2.getNumThreads(), "repeats": repeats}
    for size in SIZES:
        results[size] = {}
        for pipeline in PIPELINES:
            timings, errors = run(pipeline, size, repeats)
            results[size][pipeline] = {
                "ms": {
                    stage: [
                        float(np.median([t[stage] for t in timings]) * 1e3),
                        float(np.percentile([t[stage] for t in timings], 99) * 1e3),
                    ]
                    for stage in STAGES
                },
                "error_px": [float(errors[:, 0].mean()), float(errors[:, 1].max())],
            }
    return results


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30, help="calls per frame (8 frames)")
    args = parser.parse_args()
    results = measure(args.repeats)
    print(f"OpenCV {results['opencv']}, {results['threads']} threads")
    for size in SIZES:
        print(f"\n{size}: ms per frame, median / p99 over {8 * args.repeats} calls")
        print(f"{'pipeline':<11}" + "".join(f"{s:>16}" for s in STAGES) + "   err mean/max px")
        for pipeline in PIPELINES:
            row = results[size][pipeline]
            cells = [f"{row['ms'][stage][0]:7.2f} /{row['ms'][stage][1]:6.2f}" for stage in STAGES]
            error = row["error_px"]
            print(
                f"{pipeline:<11}"
                + "".join(f"{c:>16}" for c in cells)
                + f"   {error[0]:.3f} / {error[1]:.3f}"
            )


if __name__ == "__main__":
    main()
