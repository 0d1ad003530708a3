"""The VFP's settings (`VfpConfig`) and their YAML file.

A VFP.yaml holds `VfpConfig` fields at its top level (or under a `vfp:` key), for example

    marker_hsv_ranges: [[100, 150, 80, 130, 255, 255]]   # OpenCV HSV: a blue tool
    table_contrast: 0.25

The same block is a scenario's `shape_source: !Camera {vfp: {...}}`.
"""

import dataclasses
import math
import typing
from pathlib import Path

import cv2
import numpy as np
import yaml

from dlo_drake.errors import UserError


class VfpConfigError(UserError):
    """A bad VfpConfig field or VFP.yaml file; the message names the file and the field."""


THRESHOLD_METHODS = ("table", "background", "fixed", "otsu", "adaptive")
THINNING_TYPES = {
    "guo_hall": cv2.ximgproc.THINNING_GUOHALL,
    "zhang_suen": cv2.ximgproc.THINNING_ZHANGSUEN,
}


def _default_marker_ranges() -> list[list[int]]:
    # Red wraps around hue 0: OpenCV's 8-bit hue is 0..179 (degrees / 2), so red is two ranges.
    return [[0, 100, 80, 10, 255, 255], [170, 100, 80, 180, 255, 255]]


@dataclasses.dataclass
class VfpConfig:
    """Settings of the VFP detector (pixels unless stated). Defaults suit a cable 5-15 px wide
    that differs from the table in colour or brightness (dark, coloured or light, on a light or
    dark table), with a red marked tool, in 640x480 to 1280x720 frames."""

    # Marker (the colour-marked tool of gripper 1).
    # HSV ranges [h_lo, s_lo, v_lo, h_hi, s_hi, v_hi], inclusive, in OpenCV's 8-bit HSV (h in
    # 0..179 = degrees / 2, s and v in 0..255); a pixel in any range is marker-coloured.
    marker_hsv_ranges: list[list[int]] = dataclasses.field(default_factory=_default_marker_ranges)
    marker_open_px: int = 3  # Opening kernel (ellipse diameter) against speckle; <= 1: none.
    min_marker_area_px: int = 40  # Smallest marker blob, px^2; smaller ones are not the tool.
    marker_margin_px: int = 3  # Cable pixels within this of any marker colour are dropped.
    # A second marker-coloured blob of at least this fraction of the largest one's area (and
    # of min_marker_area_px) makes the marker ambiguous (AmbiguousMarkerError); > 1: never.
    marker_ambiguity_ratio: float = 0.5
    # A frame whose colour channels all have a standard deviation below this is uniform
    # (all black, all white, a covered lens): BlankFrameError. Grey levels; 0: no check.
    min_frame_std: float = 2.0

    # DLO segmentation.
    threshold_method: str = "table"  # One of THRESHOLD_METHODS:
    # "table": cable where the colour differs from the table's, estimated from the frame (a
    #   median over `background_kernel_px`, on a 4x smaller image), by `table_contrast` of the
    #   table's brightness, grown down to `table_contrast_low` (hysteresis): any cable colour,
    #   robust to uneven light, the table's edge and other large objects.
    # "background": cable where it is `dlo_contrast` darker (`dlo_polarity`) than the local
    #   table brightness (a grey closing over `background_kernel_px`).
    # "fixed": grey <= `dlo_threshold`; "otsu": Otsu's global threshold;
    # "adaptive": cv2.adaptiveThreshold (mean of `adaptive_block_px`, minus `adaptive_offset`).
    # With `edge_band_px` > 0 any of them becomes the paper's edge-based segmentation.
    table_contrast: float = 0.3  # "table": |colour - table| / (table brightness + 20 levels).
    table_contrast_low: float = 0.15  # "table": pixels joined to stronger ones down to this.
    dlo_polarity: str = "dark"  # "dark": cable darker than the table; "light": brighter.
    dlo_contrast: float = 0.3  # "background": relative darkening, (table - grey) / table.
    # The table estimate's window: > 2x the cable width, < the table's extent.
    background_kernel_px: int = 41
    dlo_threshold: int = 100  # "fixed": grey level 0..255.
    adaptive_block_px: int = 51  # "adaptive": odd block size.
    adaptive_offset: float = 15.0  # "adaptive": grey levels below the block mean.
    presmooth_px: int = 5  # Gaussian pre-smoothing kernel size (odd); <= 1: none.
    # Edge support: > 0 keeps only cable pixels within this distance of a Canny edge
    # (thresholds below), which drops soft-edged dark regions such as shadows. 0: off.
    edge_band_px: int = 0
    canny_low: float = 30.0
    canny_high: float = 90.0
    open_px: int = 3  # Opening kernel (ellipse diameter) of the cable mask; <= 1: none.
    close_px: int = 5  # Closing kernel: bridges mask gaps of about this size; <= 1: none.
    min_dlo_area_px: int = 100  # Smaller mask components are noise, px^2.

    # Centreline and path.
    thinning: str = "guo_hall"  # "guo_hall" (the paper's) or "zhang_suen".
    gap_bridge_px: float = 25.0  # Link skeleton ends of different pieces up to this apart.
    gap_bridge_angle_deg: float = 45.0  # ... if both ends point at each other within this.
    max_start_distance_px: float = 25.0  # The centreline must start this close to the marker.
    path_smoothing_px: float = 1.0  # Half-width of the moving average along the path; 0: none.
    refine_centreline: bool = True  # Centre the path on the cable's grey profile (sub-pixel).
    start_fit_skip_px: float = 6.0  # Skip this much of the path's start (thinning artefacts),
    start_fit_length_px: float = 15.0  # fit a curve to the next this much, and continue it to
    # the marker's edge: a line (default), or a parabola (less bias on a cable already bending
    # at the tool, but noisier: use start_fit_length_px >= 35 with it).
    start_fit_quadratic: bool = False
    # Cut the centreline where the colour along it stops being the cable's (a ferrule, a
    # connector, a tool at the far end; `vfp_path.cut_at_cable_end`). Never with a given mask.
    cut_at_cable_end: bool = True
    # Pull the far end back to `far_end_inset_widths` cable widths inside the cable's visible
    # end (`vfp_path.place_far_end`); not after a cut before an object, never with a given mask.
    place_far_end: bool = True
    # 0.5: where the centreline (the outline's medial axis) ends, the centre of a round end's
    # cap, as a drawn or simulated cable's last point lies. Hand annotations of cut ends may
    # stop further in (benchmarks/vfp_cables_dataset.yaml sets a dataset's convention).
    far_end_inset_widths: float = 0.5
    # How far back from the path's far end an object there is looked for, px (at least 8 half
    # widths + 10 px); a branch there is not a touching object.
    end_object_px: float = 40.0
    # Doubts (`dlo_drake.perception.vfp_doubts`): an error rather than confidently wrong points.
    max_branch_px: float = 30.0  # A longer branch off the path: TouchingObjectError; 0: off.
    # The mask wider than this times the cable's median width (+ 1 px) along the path:
    # LeavesCableError; a bridge between widths this far apart: CentrelineJumpError. 0: off.
    max_width_ratio: float = 2.0
    # A bridge between pieces whose colours differ by more than this (relative, as
    # `table_contrast`): CentrelineJumpError; 0: off.
    max_bridge_colour_change: float = 0.35
    # With the spacing free, points closer than this are too few for the cable:
    # TooFewPointsError (a stub of segmented noise at the marker is no cable).
    min_spacing_px: float = 4.0
    end_fit_skip_px: float = 4.0  # Replace this much of the path's far end (thinning's hook at
    end_fit_length_px: float = 15.0  # the cable's end) by the line fitted to this much before it.

    def validate(self) -> None:
        """Raise VfpConfigError naming the first bad field."""
        ranges = self.marker_hsv_ranges
        if not ranges or not all(
            len(r) == 6 and all(isinstance(v, (int, np.integer)) for v in r) for r in ranges
        ):
            raise VfpConfigError(
                "VfpConfig.marker_hsv_ranges must be a non-empty list of "
                f"[h_lo, s_lo, v_lo, h_hi, s_hi, v_hi] integers, got {ranges!r}"
            )
        if self.dlo_polarity not in ("dark", "light"):
            raise VfpConfigError(
                f"VfpConfig.dlo_polarity must be 'dark' or 'light', got {self.dlo_polarity!r}"
            )
        if self.threshold_method not in THRESHOLD_METHODS:
            raise VfpConfigError(
                f"VfpConfig.threshold_method must be one of {', '.join(THRESHOLD_METHODS)}, "
                f"got {self.threshold_method!r}"
            )
        if self.thinning not in THINNING_TYPES:
            raise VfpConfigError(
                f"VfpConfig.thinning must be one of {', '.join(THINNING_TYPES)}, "
                f"got {self.thinning!r}"
            )
        for name in (
            "marker_open_px",
            "min_marker_area_px",
            "marker_margin_px",
            "presmooth_px",
            "edge_band_px",
            "open_px",
            "close_px",
            "min_dlo_area_px",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
                raise VfpConfigError(f"VfpConfig.{name} must be an integer >= 0, got {value!r}")
        for name in ("background_kernel_px", "adaptive_block_px"):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or value < 3:
                raise VfpConfigError(f"VfpConfig.{name} must be an integer >= 3, got {value!r}")
        positive = (
            "dlo_contrast",
            "table_contrast",
            "table_contrast_low",
            "gap_bridge_angle_deg",
            "max_start_distance_px",
            "marker_ambiguity_ratio",
        )
        non_negative = (
            "min_frame_std",
            "adaptive_offset",
            "canny_low",
            "canny_high",
            "gap_bridge_px",
            "path_smoothing_px",
            "start_fit_skip_px",
            "start_fit_length_px",
            "end_fit_skip_px",
            "end_fit_length_px",
            "max_branch_px",
            "max_width_ratio",
            "max_bridge_colour_change",
            "min_spacing_px",
            "end_object_px",
            "far_end_inset_widths",
        )
        for name in positive + non_negative:
            value = getattr(self, name)
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
            ok = ok and math.isfinite(value) and (value > 0 if name in positive else value >= 0)
            if not ok:
                bound = "> 0" if name in positive else ">= 0"
                raise VfpConfigError(
                    f"VfpConfig.{name} must be a finite number {bound}, got {value!r}"
                )
        if not 0 <= self.dlo_threshold <= 255:
            raise VfpConfigError(
                f"VfpConfig.dlo_threshold must be in 0..255, got {self.dlo_threshold}"
            )
        if self.table_contrast_low > self.table_contrast:
            raise VfpConfigError(
                f"VfpConfig.table_contrast_low ({self.table_contrast_low}) must be at most "
                f"table_contrast ({self.table_contrast})"
            )
        if self.dlo_contrast >= 1:
            raise VfpConfigError(f"VfpConfig.dlo_contrast must be < 1, got {self.dlo_contrast}")


def load_vfp_config(path) -> VfpConfig:
    """The VfpConfig of a VFP.yaml file: its fields over the defaults, validated.

    Raises:
        VfpConfigError: a missing or unreadable file, an unknown field or a bad value (the
            message names the file and the field).
    """
    try:
        data = yaml.safe_load(Path(path).read_text())
    except OSError as error:
        raise VfpConfigError(f"{path}: cannot read the VFP config: {error.strerror}") from None
    except yaml.YAMLError as error:
        raise VfpConfigError(f"{path}: not valid YAML: {error}") from None
    if isinstance(data, dict) and set(data) == {"vfp"}:
        data = data["vfp"]
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise VfpConfigError(f"{path}: expected a mapping of VfpConfig fields")
    try:
        return vfp_config_from_dict(data)
    except VfpConfigError as error:
        raise VfpConfigError(f"{path}: {error}") from None


def vfp_config_from_dict(data: dict) -> VfpConfig:
    """A validated VfpConfig from a mapping of its fields (types checked, ints accepted for
    floats), or VfpConfigError naming the field."""
    fields = {field.name: field for field in dataclasses.fields(VfpConfig)}
    hints = typing.get_type_hints(VfpConfig)
    for name, value in data.items():
        if name not in fields:
            raise VfpConfigError(
                f"unknown VfpConfig field {name!r} (known: {', '.join(sorted(fields))})"
            )
        kind = hints[name]
        ok = True
        if kind is bool:
            ok = isinstance(value, bool)
        elif kind is int:
            ok = isinstance(value, int) and not isinstance(value, bool)
        elif kind is float:
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        elif kind is str:
            ok = isinstance(value, str)
        if not ok:
            raise VfpConfigError(f"VfpConfig.{name} must be of type {kind.__name__}, got {value!r}")
    config = VfpConfig(**{k: float(v) if hints[k] is float else v for k, v in data.items()})
    config.validate()
    return config
