"""VFP.yaml files, the `vfp --config/--mask` options and the first-minute commands
(`vfp-setup`, `calibrate-table`), on frames the tests render."""

import json

import cv2
import numpy as np
import pytest
import yaml

from dlo_drake.cli import main
from dlo_drake.errors import UserError
from dlo_drake.perception import vfp
from dlo_drake.perception.calibration import PlaneCalibration
from dlo_drake.testing import Camera, Scene, render, render_checkerboard

BLUE_MARKER = (200.0, 60.0, 20.0)


def test_a_vfp_yaml_sets_the_fields(tmp_path):
    """A VFP.yaml's fields (ints accepted for floats, at the top level or under `vfp:`) are
    the config's; the rest keep their defaults."""
    path = tmp_path / "VFP.yaml"
    path.write_text("marker_hsv_ranges: [[100, 120, 80, 130, 255, 255]]\ntable_contrast: 1\n")
    config = vfp.load_vfp_config(path)
    assert config.marker_hsv_ranges == [[100, 120, 80, 130, 255, 255]]
    assert config.table_contrast == 1.0 and isinstance(config.table_contrast, float)
    assert config.close_px == vfp.VfpConfig().close_px
    path.write_text("vfp: {threshold_method: background}\n")
    assert vfp.load_vfp_config(path).threshold_method == "background"
    path.write_text("")
    assert vfp.load_vfp_config(path) == vfp.VfpConfig()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("bogus_field: 1\n", "unknown VfpConfig field 'bogus_field'"),
        ("table_contrast: high\n", "VfpConfig.table_contrast must be of type float"),
        ("close_px: 2.5\n", "VfpConfig.close_px must be of type int"),
        ("table_contrast: -0.2\n", "VfpConfig.table_contrast must be a finite number > 0"),
        ("marker_hsv_ranges: [[1, 2, 3]]\n", "VfpConfig.marker_hsv_ranges must be"),
        ("threshold_method: magic\n", "VfpConfig.threshold_method must be one of"),
        ("table_contrast_low: 0.5\n", r"table_contrast_low \(0.5\) must be at most"),
        ("- 1\n- 2\n", "expected a mapping of VfpConfig fields"),
        ("a: [1,\n", "not valid YAML"),
    ],
)
def test_a_bad_vfp_yaml_names_the_file_and_the_field(tmp_path, text, message):
    """Each bad file or field is a VfpConfigError (a UserError) naming the file and field."""
    path = tmp_path / "VFP.yaml"
    path.write_text(text)
    with pytest.raises(vfp.VfpConfigError, match=message) as caught:
        vfp.load_vfp_config(path)
    assert str(caught.value).startswith(f"{path}: ")
    assert isinstance(caught.value, UserError)


def test_a_missing_vfp_yaml_is_a_user_error(tmp_path):
    """A missing VFP.yaml is a VfpConfigError naming it."""
    with pytest.raises(vfp.VfpConfigError, match="missing.yaml: cannot read"):
        vfp.load_vfp_config(tmp_path / "missing.yaml")


@pytest.fixture
def blue_frame(tmp_path):
    """A rendered frame whose marked tool is blue, written to frame.png."""
    frame = render(Scene(family="U", marker_bgr=BLUE_MARKER))
    path = tmp_path / "frame.png"
    cv2.imwrite(str(path), frame.image)
    return frame, path


def test_vfp_command_with_config_and_mask(tmp_path, blue_frame, capsys):
    """`vfp --config` takes the marker colour from VFP.yaml; `--mask` takes a cable mask in
    place of the segmentation; a bad config or mask exits 2 naming the file."""
    frame, image = blue_frame
    config = tmp_path / "VFP.yaml"
    config.write_text("marker_hsv_ranges: [[100, 120, 80, 130, 255, 255]]\n")
    assert main(["vfp", str(image), "--num-points", "10"]) == 2  # The default red: none.
    assert "no marker" in capsys.readouterr().err
    assert main(["vfp", str(image), "--num-points", "10", "--config", str(config)]) == 0
    points = np.array(json.loads(capsys.readouterr().out)["points_px"])
    assert points.shape == (10, 2)
    mask = np.zeros(frame.image.shape[:2], np.uint8)
    cv2.polylines(mask, [np.round(frame.curve_px * 16).astype(np.int32)], False, 255, 7, shift=4)
    mask_path = tmp_path / "mask.png"
    cv2.imwrite(str(mask_path), mask)
    args = ["vfp", str(image), "--num-points", "10", "--config", str(config)]
    assert main([*args, "--mask", str(mask_path)]) == 0
    from_mask = np.array(json.loads(capsys.readouterr().out)["points_px"])
    assert np.linalg.norm(from_mask - points, axis=1).max() < 2.0
    config.write_text("table_contrast: nope\n")
    assert main(args) == 2
    assert f"{config}: VfpConfig.table_contrast" in capsys.readouterr().err
    config.write_text("marker_hsv_ranges: [[100, 120, 80, 130, 255, 255]]\n")
    assert main([*args, "--mask", str(tmp_path / "none.png")]) == 2
    assert "none.png: no such mask file" in capsys.readouterr().err
    cv2.imwrite(str(mask_path), mask[:100])
    assert main([*args, "--mask", str(mask_path)]) == 2
    assert "mask.png: the mask is 640x100 px" in capsys.readouterr().err
    cv2.imwrite(str(mask_path), 0 * mask)
    assert main([*args, "--mask", str(mask_path)]) == 2
    assert "the mask is empty" in capsys.readouterr().err


def test_vfp_setup_writes_a_config_that_works(tmp_path, blue_frame, capsys):
    """`vfp-setup` finds the blue mark among the candidates, writes its HSV range and the
    contrasts to VFP.yaml and draws them; `vfp --config` with that file finds the points."""
    frame, image = blue_frame
    out, drawing = tmp_path / "VFP.yaml", tmp_path / "setup.png"
    assert main(["vfp-setup", str(image), "--out", str(out), "--debug-image", str(drawing)]) == 0
    assert "the VFP finds 10 points" in capsys.readouterr().out
    fields = yaml.safe_load(out.read_text())
    (h_lo, _s_lo, _v_lo, h_hi, _, _), *_ = fields["marker_hsv_ranges"]
    blue_hue = cv2.cvtColor(np.uint8([[BLUE_MARKER]]), cv2.COLOR_BGR2HSV)[0, 0, 0]
    assert h_lo <= blue_hue <= h_hi
    assert 0 < fields["table_contrast_low"] <= fields["table_contrast"]
    assert cv2.imread(str(drawing)).shape == frame.image.shape
    assert main(["vfp", str(image), "--num-points", "10", "--config", str(out)]) == 0
    assert main(["vfp-setup", str(tmp_path / "none.png")]) == 2
    assert "no such image file" in capsys.readouterr().err


def test_vfp_setup_without_a_marker_exits_1(tmp_path, capsys):
    """A frame with no compact saturated blob: VFP.yaml is written with a note, exit 1."""
    image = tmp_path / "frame.png"
    cv2.imwrite(str(image), render(Scene(family="U", draw_marker=False)).image)
    assert main(["vfp-setup", str(image), "--out", str(tmp_path / "VFP.yaml")]) == 1
    assert "no marker candidate" in (tmp_path / "VFP.yaml").read_text()


def test_calibrate_table_from_a_checkerboard_and_from_points(tmp_path, capsys):
    """`calibrate-table` writes the table homography from a chessboard (and from four known
    table points): pixels map back to the true metres."""
    camera = Camera(tilt_deg=10.0)
    image, corners_m, corners_px = render_checkerboard(camera, (7, 5), 0.03, (-0.09, -0.06))
    path = tmp_path / "board.png"
    cv2.imwrite(str(path), image)
    out = tmp_path / "calibration.yaml"
    args = ["calibrate-table", str(path), "--checkerboard", "7x5", "--square", "0.03"]
    assert main([*args, "--origin=-0.09,-0.06", "--out", str(out)]) == 0
    assert "RMS reprojection error" in capsys.readouterr().out
    calibration = PlaneCalibration.load(out)
    assert np.abs(calibration.to_metres(corners_px) - corners_m).max() < 1e-3
    rows = [
        [*m, *p] for m, p in zip(corners_m[[0, 6, 28, 34]], corners_px[[0, 6, 28, 34]], strict=True)
    ]
    points = tmp_path / "points.yaml"
    points.write_text(yaml.safe_dump([[float(v) for v in row] for row in rows]))
    assert main(["calibrate-table", str(path), "--points", str(points), "--out", str(out)]) == 0
    calibration = PlaneCalibration.load(out)
    assert np.abs(calibration.to_metres(corners_px) - corners_m).max() < 1e-4
    assert calibration.image_size == (640, 480)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--checkerboard", "7by5", "--square", "0.03"], "--checkerboard must be COLSxROWS"),
        (["--checkerboard", "7x5"], "--checkerboard needs --square"),
        (["--checkerboard", "7x5", "--square", "0.03", "--origin", "1"], "--origin must be X,Y"),
        (["--checkerboard", "9x9", "--square", "0.03"], "board.png: "),
        (["--points", "POINTS"], "expected a list of at least 4"),
    ],
)
def test_calibrate_table_user_errors(tmp_path, capsys, extra, message):
    """A bad argument, a frame without the board or a short points file exits 2 naming it."""
    image, _, _ = render_checkerboard(Camera(), (7, 5), 0.03)
    path = tmp_path / "board.png"
    cv2.imwrite(str(path), image)
    points = tmp_path / "points.yaml"
    points.write_text("[[0, 0, 1, 1]]\n")
    extra = [str(points) if arg == "POINTS" else arg for arg in extra]
    out = str(tmp_path / "calibration.yaml")
    assert main(["calibrate-table", str(path), *extra, "--out", out]) == 2
    assert message in capsys.readouterr().err


def test_a_scenario_camera_takes_a_vfp_block():
    """`shape_source: !Camera {vfp: {...}}` holds VfpConfig fields; an unknown or bad one is
    a ScenarioError naming shape_source.vfp."""
    from dlo_drake.scenario import ScenarioError, load_scenario

    file = "diagrams/camera_loop.yaml"
    ranges = "[[100, 120, 80, 130, 255, 255]]"
    scenario = load_scenario(
        file, "U1", f"{{shape_source: !Camera {{vfp: {{marker_hsv_ranges: {ranges}}}}}}}"
    )
    assert scenario.shape_source.vfp.marker_hsv_ranges == [[100, 120, 80, 130, 255, 255]]
    with pytest.raises(ScenarioError, match="shape_source.vfp.bogus"):
        load_scenario(file, "U1", "{shape_source: !Camera {vfp: {bogus: 1}}}")
    with pytest.raises(ScenarioError, match="shape_source.vfp: VfpConfig.table_contrast"):
        load_scenario(file, "U1", "{shape_source: !Camera {vfp: {table_contrast: -1}}}")
