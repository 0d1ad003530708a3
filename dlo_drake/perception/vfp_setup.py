"""A first VFP configuration from one frame of a new camera: the marker, the cable's contrast.

`suggest_vfp_config` finds the marker candidates (compact, saturated blobs: a tool's colour
mark, not a cable, which is long and thin) and the cable/table contrast next to the chosen
one, and returns a starting `VfpConfig` with what it found, for `dlo-drake vfp-setup`.
"""

import dataclasses

import cv2
import numpy as np

from dlo_drake.perception.vfp_config import VfpConfig
from dlo_drake.perception.vfp_errors import check_image
from dlo_drake.perception.vfp_segmentation import disc, table_contrast, table_estimate

MIN_SATURATION = 110  # OpenCV 8-bit HSV: a marker colour is at least this saturated,
MIN_VALUE = 70  # and this bright.
HUE_MARGIN = 8  # Hue half-width of the suggested range (OpenCV units, degrees / 2).


@dataclasses.dataclass
class MarkerCandidate:
    """A compact saturated blob: a marked tool's possible colour mark (px, OpenCV HSV)."""

    centroid_px: np.ndarray  # (u, v).
    area_px: int
    hue: float  # Median hue, 0..179.
    saturation: float  # 10th percentile of the blob's saturation.
    value: float  # 10th percentile of its value.
    compactness: float  # Area / area of its minimum bounding rectangle, 0..1.
    aspect: float  # Long / short side of that rectangle, >= 1.
    contour: np.ndarray  # (K, 1, 2) int, for drawing.

    def hsv_ranges(self) -> list[list[int]]:
        """OpenCV HSV ranges around this blob's colour (two when the hue wraps at 0)."""
        s = int(max(60, self.saturation - 30))
        v = int(max(40, self.value - 40))
        lo, hi = int(round(self.hue)) - HUE_MARGIN, int(round(self.hue)) + HUE_MARGIN
        if lo < 0:
            return [[0, s, v, hi, 255, 255], [180 + lo, s, v, 179, 255, 255]]
        if hi > 179:
            return [[lo, s, v, 179, 255, 255], [0, s, v, hi - 180, 255, 255]]
        return [[lo, s, v, hi, 255, 255]]


@dataclasses.dataclass
class Setup:
    """What `suggest_vfp_config` found: the config and the evidence for it."""

    config: VfpConfig
    candidates: list[MarkerCandidate]  # Best first; the config uses the first.
    cable_contrast: float | None  # Median `table_contrast` on the cable by the marker.
    table_contrast_p99: float  # 99th percentile of `table_contrast` off the cable mask.
    cable_mask: np.ndarray  # (H, W) uint8 255 on the segmented pixels, for drawing.
    notes: list[str]  # Warnings to read before trusting the config.


def marker_candidates(image: np.ndarray, min_area_px: int = 40) -> list[MarkerCandidate]:
    """Compact saturated blobs of one hue, of at least `min_area_px`, the most marker-like
    first (compact, large; long thin blobs, such as coloured cables, last).

    Blobs are found per hue band (`2 * HUE_MARGIN` wide, every `HUE_MARGIN`), so a mark that
    touches a cable of another colour is a blob of its own; one seen in two bands counts once.
    """
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
    hue = hsv[:, :, 0].astype(np.int16)
    saturated = cv2.inRange(hsv, (0, MIN_SATURATION, MIN_VALUE), (179, 255, 255)) > 0
    candidates = []
    for centre in range(0, 180, HUE_MARGIN):
        distance = np.abs(hue - centre)
        band = saturated & (np.minimum(distance, 180 - distance) <= HUE_MARGIN)
        mask = cv2.morphologyEx(band.astype(np.uint8) * 255, cv2.MORPH_OPEN, disc(3))
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        for contour in contours:
            candidate = _candidate(hsv, mask, contour, min_area_px)
            if candidate is not None and not any(
                np.linalg.norm(candidate.centroid_px - c.centroid_px) < 3.0 for c in candidates
            ):
                candidates.append(candidate)
    candidates.sort(key=lambda c: (c.aspect < 3.0, c.compactness * np.sqrt(c.area_px)))
    return candidates[::-1]


def _candidate(hsv, mask, contour, min_area_px) -> MarkerCandidate | None:
    """The MarkerCandidate of one blob's outer `contour` in `mask`, or None if too small."""
    area = cv2.contourArea(contour)
    moments = cv2.moments(contour)
    if area < min_area_px or moments["m00"] <= 0:
        return None
    blob = np.zeros(mask.shape, np.uint8)
    cv2.drawContours(blob, [contour], 0, 255, cv2.FILLED)
    pixels = hsv[(blob > 0) & (mask > 0)]
    if len(pixels) < min_area_px:
        return None
    (_, _), (w, h), _ = cv2.minAreaRect(contour)
    hue = pixels[:, 0].astype(float)
    # The circular median of the hue (red wraps at 0).
    shift = 90.0 if np.mean((hue < 30) | (hue > 150)) > 0.5 else 0.0
    return MarkerCandidate(
        centroid_px=np.array([moments["m10"], moments["m01"]]) / moments["m00"],
        area_px=int(len(pixels)),
        hue=float((np.median((hue + shift) % 180) - shift) % 180),
        saturation=float(np.percentile(pixels[:, 1], 10)),
        value=float(np.percentile(pixels[:, 2], 10)),
        compactness=float(area / max(w * h, 1.0)),
        aspect=float(max(w, h) / max(min(w, h), 1.0)),
        contour=contour,
    )


def suggest_vfp_config(image_bgr: np.ndarray, base: VfpConfig | None = None) -> Setup:
    """A starting VfpConfig for frames like `image_bgr`: the best marker candidate's colour,
    and table contrasts halfway between the table's noise and the cable by the marker.

    Args:
        image_bgr: one frame, (H, W, 3) uint8 BGR, with the marked tool and the cable.
        base: the settings to start from (None: the defaults).
    """
    image = check_image(image_bgr)
    config = dataclasses.replace(base or VfpConfig())
    notes = []
    candidates = marker_candidates(image, config.min_marker_area_px)
    contrast = table_contrast(image, table_estimate(image, config.background_kernel_px), config)
    segmented = np.where(contrast >= config.table_contrast_low, 255, 0).astype(np.uint8)
    cable_contrast = None
    if not candidates:
        notes.append("no marker candidate: no compact saturated blob; paint the tool's mark")
    else:
        best = candidates[0]
        config.marker_hsv_ranges = best.hsv_ranges()
        if best.aspect >= 3.0:
            notes.append(
                f"the best marker candidate is elongated (aspect {best.aspect:.1f}): a cable?"
            )
        similar = [
            c
            for c in candidates[1:]
            if min(abs(c.hue - best.hue), 180 - abs(c.hue - best.hue)) <= HUE_MARGIN
        ]
        if similar:
            notes.append(
                f"{len(similar)} other blob(s) share the marker's hue (largest "
                f"{max(c.area_px for c in similar)} px): pick a mark colour found nowhere else"
            )
        # The cable by the marker: segmented pixels in a ring just outside the marker blob.
        blob = np.zeros(image.shape[:2], np.uint8)
        cv2.drawContours(blob, [best.contour], 0, 255, cv2.FILLED)
        radius = int(np.sqrt(best.area_px / np.pi))
        ring = cv2.dilate(blob, disc(2 * radius + 21)) & ~cv2.dilate(blob, disc(7))
        on_cable = contrast[(ring > 0) & (segmented > 0)]
        if on_cable.size >= 10:
            cable_contrast = float(np.median(on_cable))
        else:
            notes.append("no cable found next to the marker candidate")
    off = contrast[segmented == 0]
    noise = float(np.percentile(off, 99)) if off.size else 0.0
    if cable_contrast is not None:
        high = float(np.clip(0.5 * cable_contrast, 0.1, 0.6))
        config.table_contrast = round(high, 3)
        config.table_contrast_low = round(float(max(0.5 * high, min(noise * 1.5, high))), 3)
        if cable_contrast < 2.0 * noise:
            notes.append(
                f"weak cable/table contrast ({cable_contrast:.2f} against table noise "
                f"{noise:.2f}): light the table evenly or use --mask from a learned segmenter"
            )
    config.validate()
    return Setup(config, candidates, cable_contrast, noise, segmented, notes)


def draw_setup(image_bgr: np.ndarray, setup: Setup) -> np.ndarray:
    """The frame with the segmented pixels green, the marker candidates outlined (the chosen
    one magenta, numbered from 1, the others cyan), and the notes in a banner."""
    image = check_image(image_bgr).copy()
    on = setup.cable_mask > 0
    image[on] = (0.5 * image[on] + 0.5 * np.array([60, 200, 60])).astype(np.uint8)
    for k, candidate in enumerate(setup.candidates[:9]):
        colour = (255, 0, 255) if k == 0 else (255, 255, 0)
        cv2.drawContours(image, [candidate.contour], 0, colour, 2)
        u, v = (int(round(c)) for c in candidate.centroid_px)
        cv2.putText(image, str(k + 1), (u + 10, v - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.5, colour, 2)
    contrast = setup.cable_contrast or 0
    lines = [
        f"cable contrast {contrast:.2f}, table p99 {setup.table_contrast_p99:.2f}",
        *setup.notes,
    ]
    cv2.rectangle(image, (0, 0), (image.shape[1], 18 * len(lines) + 4), (0, 0, 0), -1)
    for k, line in enumerate(lines):
        cv2.putText(
            image, line[:90], (6, 16 + 18 * k), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1
        )
    return image
