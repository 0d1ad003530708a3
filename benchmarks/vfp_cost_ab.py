"""The VFP's cost per frame against a git revision's, the two interleaved call by call.

A shared machine's speed moves by 40 % and more within minutes, so two runs of vfp_cost.py
minutes apart do not compare. This copies REV's package (`git archive`) as `dlo_drake_rev`,
runs its `vfp.detect` and the working tree's alternately on vfp_cost.py's frames (one OpenCV
thread), and prints, per frame set, the median ms of each, their ratio and whether the two give
the same points. With `--photos DIR` also on a folder of annotated photos (vfp_real.py's
format): each photo's first case, its marker painted as vfp_real.py paints it, spacing free.

    .venv/bin/python benchmarks/vfp_cost_ab.py REV [--rounds 20] [--photos DIR] [--json OUT]
"""

import argparse
import importlib
import io
import json
import re
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
import vfp_cost
import vfp_real

from dlo_drake.perception import vfp

ROOT = Path(__file__).resolve().parents[1]


def revision_vfp(revision: str, folder: Path):
    """`dlo_drake.perception.vfp` of `revision`, imported as `dlo_drake_rev` from `folder`."""
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", revision, "dlo_drake"],
        capture_output=True,
        check=True,
    ).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(folder, filter="data")
    package = folder / "dlo_drake_rev"
    (folder / "dlo_drake").rename(package)
    for source in package.rglob("*.py"):
        source.write_text(re.sub(r"\bdlo_drake\b", "dlo_drake_rev", source.read_text()))
    sys.path.insert(0, str(folder))
    return importlib.import_module("dlo_drake_rev.perception.vfp")


def photo_calls(folder: Path) -> list[tuple]:
    """[(image, spacing None, config)]: each annotated photo's first case (vfp_real.py's
    `first_cases`, its marker painted as vfp_real.py paints it)."""
    return [
        (image, None, vfp.VfpConfig(marker_hsv_ranges=ranges))
        for image, _polyline, ranges in vfp_real.first_cases(folder)
    ]


def points(module, image, spacing, config):
    """The points of `module.detect`, or the name of the VfpError it raises."""
    try:
        return module.detect(image, vfp_cost.NUM_POINTS, spacing, config).points_px
    except module.VfpError as error:
        return type(error).__name__


def compare(old, rounds: int, photos: Path | None) -> dict:
    """{frame set: {rev_ms, ms, ratio, same_points}} over vfp_cost.py's frames (and photos)."""
    sets = {size: [(f.image, s, None) for f, s in vfp_cost.frames(size)] for size in vfp_cost.SIZES}
    if photos is not None:
        sets[f"photos {photos.name}"] = photo_calls(photos)
    results = {}
    for size, calls in sets.items():
        same = True
        for image, spacing, config in calls:
            a, b = points(old, image, spacing, config), points(vfp, image, spacing, config)
            same &= type(a) is type(b) and bool(np.array_equal(a, b))
        times = {"rev": [], "tree": []}
        for _ in range(rounds):
            for image, spacing, config in calls:
                for name, module in (("rev", old), ("tree", vfp)):
                    clock = time.perf_counter()
                    points(module, image, spacing, config)
                    times[name].append(time.perf_counter() - clock)
        rev_ms, ms = (float(np.median(times[name]) * 1e3) for name in ("rev", "tree"))
        results[size] = {"rev_ms": rev_ms, "ms": ms, "ratio": ms / rev_ms, "same_points": same}
        print(
            f"{size:<13} {rev_ms:7.2f} ms at the revision, {ms:7.2f} ms here: {ms / rev_ms:.3f}x"
            f" ({len(times['tree'])} calls each; {'the same' if same else 'other'} points)",
            flush=True,
        )
    return results


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("revision", help="a git revision of this repository, e.g. HEAD~3")
    parser.add_argument("--rounds", type=int, default=20, help="calls per frame and side")
    parser.add_argument("--photos", type=Path, help="also a folder of annotated photos")
    parser.add_argument("--json", type=Path, help="write the results here")
    args = parser.parse_args()
    if args.photos is not None and not any(args.photos.glob("*.jpg")):
        sys.exit(f"vfp_cost_ab.py: --photos {args.photos}: expected a folder of annotated *.jpg")
    cv2.setNumThreads(1)
    with tempfile.TemporaryDirectory() as folder:
        try:
            old = revision_vfp(args.revision, Path(folder))
        except subprocess.CalledProcessError as error:
            reason = error.stderr.decode().strip()
            sys.exit(f"vfp_cost_ab.py: git archive {args.revision}: {reason}")
        commit = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--short", args.revision],
            capture_output=True, text=True, check=True,
        ).stdout.strip()  # fmt: skip
        measured = compare(old, args.rounds, args.photos)
        results = {"revision": commit, "rounds": args.rounds, **measured}
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
