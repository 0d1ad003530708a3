"""benchmarks/vfp_real.py, the real-photo protocol, on a folder of rendered photos annotated in
its format: the true centreline scores every case good, an annotation off the cable none."""

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from dlo_drake.testing import Scene, render

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "vfp_real.py"
SCENES = {
    "00000": Scene(family="U", draw_marker=False, seed=1),
    "00001": Scene(family="S", draw_marker=False, noise_sigma=3.0, seed=2),
}


def write_photo(folder: Path, stem: str, scene: Scene, sideways_px: float) -> None:
    """`stem`.jpg, its mask and its annotation (a point every 17 px of the true centreline,
    as the dataset's, moved `sideways_px` along the normal)."""
    frame = render(scene)
    cv2.imwrite(str(folder / f"{stem}.jpg"), frame.image, [cv2.IMWRITE_JPEG_QUALITY, 95])
    gray = cv2.cvtColor(frame.image, cv2.COLOR_BGR2GRAY).astype(float)
    cable = np.mean(scene.cable_bgr)
    mask = gray < 0.5 * (scene.table_gray + cable)
    cv2.imwrite(str(folder / f"{stem}_mask_0.png"), np.where(mask, 255, 0).astype(np.uint8))
    curve = frame.curve_px
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(curve, axis=0), axis=1))])
    at = np.append(np.arange(0.0, arc[-1], 17.0), arc[-1])
    points = np.column_stack([np.interp(at, arc, curve[:, 0]), np.interp(at, arc, curve[:, 1])])
    tangent = np.gradient(points, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    points += sideways_px * np.column_stack([-tangent[:, 1], tangent[:, 0]])
    values = " ".join(f"{u:.2f} {v:.2f}" for u, v in points)
    (folder / f"{stem}.txt").write_text(f"{len(points)} {values}\n")


def run_benchmark(folder: Path, *options) -> dict:
    out = folder / "results.json"
    completed = subprocess.run(
        [sys.executable, str(SCRIPT), str(folder), "--out", str(out), *options],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert completed.returncode == 0, completed.stderr
    return json.loads(out.read_text())


@pytest.mark.parametrize("options", [(), ("--mask",)], ids=["segmented", "given_mask"])
def test_the_true_centreline_scores_every_case_good(tmp_path, options):
    for stem, scene in SCENES.items():
        write_photo(tmp_path, stem, scene, sideways_px=0.0)
    results = run_benchmark(tmp_path, *options)
    # Each photo's cable, each end marked in turn, in both modes.
    assert len(results["cases"]) == 2 * 2 * 2
    for mode in ("clean", "cluttered"):
        assert results[mode]["good_rate"] == 1.0, [
            (r["image"], r["end"], r["kind"]) for r in results["cases"] if r["kind"] != "good"
        ]
        assert results[mode]["confidently_wrong_rate"] == 0.0
        assert results[mode]["max_px_good"] < 2.0
    assert not (tmp_path / "results.misses.png").exists()


def test_an_annotation_off_the_cable_scores_no_case_good(tmp_path):
    for stem, scene in SCENES.items():
        write_photo(tmp_path, stem, scene, sideways_px=5.0)
    results = run_benchmark(tmp_path)
    for mode in ("clean", "cluttered"):
        assert results[mode]["good_rate"] == 0.0
        assert results[mode]["misses_by_kind"]["interior"] == results[mode]["cases"] == 4
    assert (tmp_path / "results.misses.png").exists()
