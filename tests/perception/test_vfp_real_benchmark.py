"""benchmarks/vfp_real.py, the real-photo protocol, on a folder of rendered photos annotated in
its format: the true centreline scores every case good, an annotation off the cable none."""

import importlib.util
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


def _benchmark_module():
    spec = importlib.util.spec_from_file_location("vfp_real", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_inset_ceiling_is_the_best_share_of_ends_in_the_good_window():
    """Point N x px inside the tip is good for an annotated end o px inside it when
    -12 <= o - x <= 6: ends spread over 18 px fit one inset, over 19 px not all do; ends at
    a fixed number of widths fit one inset in widths, not one in px."""
    ceiling = _benchmark_module().inset_ceiling
    widths = np.full(3, 7.0)
    spread = ceiling(np.array([0.0, 9.0, 18.0]), widths)
    assert spread["share_px"] == 1.0 and spread["inset_px"] == 12.0
    assert ceiling(np.array([0.0, 9.0, 19.0]), widths)["share_px"] == pytest.approx(2 / 3)
    scaled = ceiling(np.array([10.0, 20.0, 40.0]), np.array([5.0, 10.0, 20.0]))
    assert scaled["share_px"] == pytest.approx(2 / 3)
    assert scaled["share_widths"] == 1.0
    assert 2.0 - 6.0 / 20.0 <= scaled["inset_widths"] <= 2.0 + 12.0 / 20.0


def test_the_mask_end_is_measured_along_the_end_tangent_near_the_line():
    """A band 7 px wide along a horizontal line ending at u = 50 that reaches u = 58, and a
    blob off to the side farther on (not the cable's end): 8 px beyond the end."""
    mask = np.zeros((60, 100), bool)
    mask[27:34, 10:59] = True
    mask[0:5, 80:90] = True
    line = np.array([[10.0, 30.0], [30.0, 30.0], [50.0, 30.0]])
    assert _benchmark_module().mask_end_beyond_end(line, mask, 7.0) == 8.0
