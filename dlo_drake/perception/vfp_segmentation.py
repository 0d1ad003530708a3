"""The VFP's segmentation: the marked tool by colour, the cable by its difference from the
table (or by grey level), as masks and components for the centreline."""

import dataclasses
import math

import cv2
import numpy as np

from dlo_drake.perception.vfp_config import VfpConfig
from dlo_drake.perception.vfp_debug import canvas
from dlo_drake.perception.vfp_errors import AmbiguousMarkerError, BlankFrameError, NoMarkerError

# Two table estimates differing by this much (`table_contrast`'s measure, about 0.01 across
# a plain table) straddle an edge of the table: its border, a large object.
TABLE_EDGE_CONTRAST = 0.05


def check_not_blank(image: np.ndarray, config: VfpConfig) -> None:
    """BlankFrameError if every channel of `image` is nearly constant."""
    if config.min_frame_std <= 0:
        return
    # Every 8th row first: a channel's variance is at least that of a part of its pixels
    # times the part's share (the law of total variance), so a frame spread enough there
    # (a margin of 1 % for the rounding) is not blank, at an eighth of the cost.
    rows = image[::8]
    _, std = cv2.meanStdDev(rows)
    share = rows.shape[0] / image.shape[0]
    if share * float(std.max()) ** 2 >= 1.01 * config.min_frame_std**2:
        return
    mean, std = cv2.meanStdDev(image)
    if float(std.max()) < config.min_frame_std:
        grey = float(mean.mean())
        raise BlankFrameError(
            f"blank frame: uniform at grey level {grey:.0f} (channel std {float(std.max()):.2f} "
            f"< min_frame_std = {config.min_frame_std}): lens covered, lights off or a dead "
            "camera",
            canvas(image, message=f"blank frame (grey {grey:.0f})"),
        )


def disc(diameter: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (int(diameter), int(diameter)))


@dataclasses.dataclass
class Marker:
    """The marker blob: mask (uint8 0/255), centroid (u, v), boundary contour (K, 2) through
    its boundary pixels' centres, and median BGR colour."""

    mask: np.ndarray
    centroid: np.ndarray
    contour: np.ndarray
    bgr: np.ndarray


def find_marker(image: np.ndarray, config: VfpConfig):
    """(mask of every marker-coloured pixel, the marker blob) or NoMarkerError."""
    colour = _in_ranges(cv2.cvtColor(image, cv2.COLOR_BGR2HSV), config.marker_hsv_ranges)
    # The opening and the contours in the marker colours' box grown by the opening's reach
    # (and a pixel), often a small part of the frame: beyond the box the mask is empty, as it
    # is beyond the frame for OpenCV's morphology (the opening stays in the box), so both are
    # the same there.
    x, y, w, h = cv2.boundingRect(colour)
    reach = max(config.marker_open_px // 2, 1)
    height, width = colour.shape
    x0, y0 = max(x - reach, 0), max(y - reach, 0)
    box = (slice(y0, min(y + h + reach, height)), slice(x0, min(x + w + reach, width)))
    if config.marker_open_px > 1 and w > 0:
        colour[box] = cv2.morphologyEx(colour[box], cv2.MORPH_OPEN, disc(config.marker_open_px))
    # The marker-coloured blob of largest area (outer contours: a blob's holes count as its),
    # and the runner-up, which must not be comparable.
    contours, _ = cv2.findContours(
        colour[box], cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE, offset=(x0, y0)
    )
    blobs = [_filled(c) for c in sorted(contours, key=cv2.contourArea, reverse=True)[:2]]
    blobs.sort(key=lambda blob: blob[3], reverse=True)
    largest = blobs[0][3] if blobs else 0
    if largest < config.min_marker_area_px:
        raise NoMarkerError(
            f"no marker found: the largest marker-coloured blob has {largest} px, fewer than "
            f"min_marker_area_px = {config.min_marker_area_px} (HSV ranges "
            f"{config.marker_hsv_ranges})",
            canvas(image, marker_mask=colour, message=f"no marker (largest blob {largest} px)"),
        )
    contour, (x, y), roi, _ = blobs[0]
    centroid = _centroid(roi, x, y)
    second = blobs[1][3] if len(blobs) > 1 else 0
    if second >= max(config.min_marker_area_px, config.marker_ambiguity_ratio * largest):
        other = _centroid(blobs[1][2], *blobs[1][1])
        raise AmbiguousMarkerError(
            f"ambiguous marker: two marker-coloured blobs of {largest} and {second} px at "
            f"({centroid[0]:.0f}, {centroid[1]:.0f}) and ({other[0]:.0f}, {other[1]:.0f}) px "
            f"(the second has over marker_ambiguity_ratio = {config.marker_ambiguity_ratio} "
            "of the first's area)",
            canvas(image, marker_mask=colour, message="ambiguous marker: two blobs"),
            (largest, second),
            (centroid, other),
        )
    blob = np.zeros_like(colour)
    blob[y : y + roi.shape[0], x : x + roi.shape[1]] = roi
    contour = contour.reshape(-1, 2).astype(float)
    # The marker's own colour: of its pixels away from its edge, the most colourful quarter
    # (a blur mixes the edge, and anything lying on the marker, into the rest).
    inner = cv2.erode(roi, disc(5))
    if not inner.any():
        inner = roi
    colours = image[y : y + roi.shape[0], x : x + roi.shape[1]][inner > 0].astype(float)
    chroma = np.linalg.norm(colours - colours.mean(axis=1, keepdims=True), axis=1)
    colourful = np.sort(colours[chroma >= _upper_quartile(chroma)], axis=0)
    # The median per channel (np.median's, exactly: the middle levels are whole numbers).
    marker_bgr = (colourful[(len(colourful) - 1) // 2] + colourful[len(colourful) // 2]) / 2
    marker = Marker(blob, centroid, contour, marker_bgr)
    return colour, marker


def _in_ranges(hsv: np.ndarray, ranges) -> np.ndarray:
    """(H, W) uint8 0/255: where `hsv` lies in any of the (h0, s0, v0, h1, s1, v1) `ranges`,
    bounds included. Per channel, the ranges sharing their saturation and value bounds (the
    two of a red hue wrapping around 0) sharing those tests: OpenCV's 3-channel inRange costs
    about as much as 5 single-channel ones."""
    hue, saturation, value = cv2.split(hsv)
    hues = {}
    for h0, s0, v0, h1, s1, v1 in ranges:
        hues.setdefault((s0, s1, v0, v1), []).append((h0, h1))
    colour = None
    for (s0, s1, v0, v1), bounds in hues.items():
        within = cv2.inRange(hue, *bounds[0])
        for h0, h1 in bounds[1:]:
            within |= cv2.inRange(hue, h0, h1)
        within &= cv2.inRange(saturation, s0, s1)
        within &= cv2.inRange(value, v0, v1)
        colour = within if colour is None else colour | within
    return colour


def _upper_quartile(values: np.ndarray) -> float:
    """np.percentile(values, 75), the same number by its own arithmetic (linear interpolation
    between the two order statistics, from the upper one when past halfway) without its
    general machinery, which costs several times the rest of the marker's colour."""
    position = (len(values) - 1) * 0.75
    below = int(position)
    above = min(below + 1, len(values) - 1)
    ordered = np.partition(values, [below, above])
    low, high = float(ordered[below]), float(ordered[above])
    fraction = position - below
    if fraction >= 0.5:
        return high - (high - low) * (1 - fraction)
    return low + (high - low) * fraction


def _filled(contour):
    """(contour, (x, y) of its box, the filled blob in the box (uint8 0/255), its area px^2)."""
    x, y, w, h = cv2.boundingRect(contour)
    roi = np.zeros((h, w), np.uint8)
    cv2.drawContours(roi, [contour], 0, 255, cv2.FILLED, offset=(-x, -y))
    return contour, (x, y), roi, cv2.countNonZero(roi)


def _centroid(roi: np.ndarray, x: int, y: int) -> np.ndarray:
    """The (u, v) centroid of the blob `roi` whose box starts at (x, y)."""
    moments = cv2.moments(roi, binaryImage=True)
    return np.array([x + moments["m10"] / moments["m00"], y + moments["m01"] / moments["m00"]])


def segment_dlo(image: np.ndarray, marker_colour: np.ndarray, config: VfpConfig):
    """(cable mask, its pieces, cable-dark image, table) of the frame's cable segmentation.

    The mask (uint8 0/255) holds the components of at least min_dlo_area_px, marker colours
    excluded; pieces are (bounding-box slices, boolean mask in the box) per component; the
    cable-dark image (uint8, the cable darker than the table whatever its colour) is what the
    centreline refinement reads across the cable; the table is its BGR estimate
    (`table_estimate`), which tells where the cable ends.
    """
    table = table_estimate(image, config.background_kernel_px)
    if config.threshold_method == "table":
        mask, dark = _table_difference(image, table, config)
    else:
        mask, dark = _grey_threshold(image, config)
    if config.edge_band_px > 0:
        edges = cv2.Canny(dark, config.canny_low, config.canny_high)
        mask &= cv2.dilate(edges, disc(2 * config.edge_band_px + 1))
    mask, box = _opened_closed(mask, config)
    kept, pieces = _components(mask, marker_colour, config, box)
    return kept, pieces, dark, table


def _opened_closed(mask: np.ndarray, config: VfpConfig):
    """(`mask` opened by an `open_px` disc then closed by a `close_px` one, the box (slices)
    holding it with a pixel to spare, or None when empty).

    Both in the mask's box grown by the opening's reach and twice the closing's (its erosion
    then sees the zeros beyond its dilation), often a small part of the frame: beyond the box
    the mask is empty, as it is beyond the frame for OpenCV's morphology, and stays so."""
    opening, closing = config.open_px > 1, config.close_px > 1
    reach = max(config.open_px // 2 if opening else 0, 2 * (config.close_px // 2) if closing else 0)
    box = _grown_box(mask, reach + 1)
    if box is None or not (opening or closing):
        return mask, box
    part = mask[box]
    if opening:
        part = cv2.morphologyEx(part, cv2.MORPH_OPEN, disc(config.open_px))
    if closing:
        part = cv2.morphologyEx(part, cv2.MORPH_CLOSE, disc(config.close_px))
    mask = np.zeros_like(mask)
    mask[box] = part
    return mask, box


def _grown_box(mask: np.ndarray, reach: int):
    """(row slice, column slice) of the bounding box of `mask`'s non-zero pixels grown by
    `reach` px, within the frame; None for an empty mask."""
    x, y, w, h = cv2.boundingRect(mask)
    if w == 0:
        return None
    height, width = mask.shape
    return (
        slice(max(y - reach, 0), min(y + h + reach, height)),
        slice(max(x - reach, 0), min(x + w + reach, width)),
    )


def given_mask_pieces(mask: np.ndarray, marker_colour: np.ndarray, config: VfpConfig):
    """`segment_dlo`'s (cable mask, pieces, cable-dark image) of a cable mask given by another
    segmenter (non-zero on the cable), its blurred inverse as the cable-dark image and no
    table estimate (the mask says where the cable ends)."""
    binary = np.where(mask > 0, 255, 0).astype(np.uint8)
    kept, pieces = _components(binary, marker_colour, config)
    dark = cv2.GaussianBlur(255 - binary, (5, 5), 0)
    return kept, pieces, dark, None


def table_estimate(image: np.ndarray, kernel_px: int) -> np.ndarray:
    """The table's BGR appearance under the cable, (H, W, 3) uint8: a per-channel median over
    `kernel_px` (on a 4x smaller image, then interpolated back). A median keeps the table's
    own edges (its border, a large object) and removes anything thinner than half the window.
    """
    height, width = image.shape[:2]
    table = cv2.medianBlur(_quarter(image), max(3, (kernel_px // 4) | 1))
    return cv2.resize(table, (width, height), interpolation=cv2.INTER_LINEAR)


def _quarter(image: np.ndarray) -> np.ndarray:
    """`image` 4x smaller by OpenCV's INTER_AREA, the same levels. When 4 divides both sides,
    each 4x4 block's mean, rounded to the nearest level (ties to even): its sum, exactly, from
    two 2x INTER_AREA steps (vectorised; OpenCV's 4x is a scalar loop) on the levels times 16
    in uint16 (each step's mean of four multiples of 4 is exact), then divided by 16 with the
    same rounding."""
    height, width = image.shape[:2]
    size = (max(1, width // 4), max(1, height // 4))
    if height % 4 or width % 4:
        return cv2.resize(image, size, interpolation=cv2.INTER_AREA)
    sums = np.left_shift(image, 4, dtype=np.uint16)
    sums = cv2.resize(sums, (width // 2, height // 2), interpolation=cv2.INTER_AREA)
    sums = cv2.resize(sums, size, interpolation=cv2.INTER_AREA)
    return cv2.convertScaleAbs(sums, alpha=1.0 / 16.0)


def table_contrast(image: np.ndarray, table: np.ndarray, config: VfpConfig) -> np.ndarray:
    """(H, W) float32: how much each pixel differs from the table, |bgr - table| (Euclidean
    over the channels, after pre-smoothing) / (the table's mean level + 20), `table` being
    `table_estimate`'s. About 0.01 on the table, 0.3 to 1 on a cable of any colour."""
    return _contrast(_presmoothed(image, config), table)


def _presmoothed(image: np.ndarray, config: VfpConfig) -> np.ndarray:
    """`image` after the Gaussian pre-smoothing of `presmooth_px` (itself when <= 1)."""
    if config.presmooth_px <= 1:
        return image
    k = config.presmooth_px | 1
    return cv2.GaussianBlur(image, (k, k), 0)


def _contrast(smooth: np.ndarray, table: np.ndarray) -> np.ndarray:
    """`table_contrast` of the pre-smoothed image `smooth`."""
    difference = cv2.absdiff(smooth, table)
    squared = cv2.multiply(difference, difference, dtype=cv2.CV_32F)  # Exact: integers.
    squared = cv2.transform(squared, np.ones((1, 3), np.float32))
    return cv2.sqrt(squared) / cv2.add(_brightness(table), 20.0, dtype=cv2.CV_32F)


def _brightness(table: np.ndarray) -> np.ndarray:
    """(H, W) uint8: the mean of `table`'s 3 channels, rounded to the nearest level (a sum of
    3 levels is never a half-integer 3 times over). From integer sums: the same as
    `cv2.transform` with weights 1/3, which takes its slow general path for 3 -> 1 channels
    (and numpy's additions into uint16 are twice as fast as OpenCV's of mixed depths)."""
    blue, green, red = cv2.split(table)
    total = np.add(blue, green, dtype=np.uint16)
    total += red
    return cv2.convertScaleAbs(total, alpha=1.0 / 3.0)


def _table_difference(image: np.ndarray, table: np.ndarray, config: VfpConfig):
    """(mask, cable-dark image) of the "table" method: hysteresis on `table_contrast`."""
    smooth = _presmoothed(image, config)
    contrast = _contrast(smooth, table)
    weak = cv2.compare(contrast, config.table_contrast_low, cv2.CMP_GE)
    _table_seen_around(contrast, weak, smooth, table, config)
    # The components in the weak pixels' box only (often a small part of the frame: the cable
    # and nothing else); they are the same there, whatever their numbering.
    x, y, w, h = cv2.boundingRect(weak)
    box = (slice(y, y + h), slice(x, x + w))
    mask = weak
    if w > 0:
        count, labels = cv2.connectedComponents(weak[box], connectivity=8)
        strong = np.zeros(count, np.uint8)
        strong[labels[contrast[box] >= config.table_contrast]] = 255
        strong[0] = 0
        # Every weak component strong (often): the weak mask itself.
        if not strong[1:].all():
            mask = np.zeros_like(weak)
            mask[box] = np.take(strong, labels)
    dark = 255 - cv2.convertScaleAbs(contrast, alpha=255.0)
    return mask, dark


def _table_seen_around(contrast, weak, smooth, table, config: VfpConfig) -> None:
    """Drop from `weak` (in place) the weak pixels (`contrast`: `table_contrast`'s, of the
    pre-smoothed image `smooth`) that match the table estimated half a window away in one of
    8 directions (their difference from it under `table_contrast_low`).

    Near the table's own edge (its border, a large dark object) the centred median mixes the
    two sides, and a strip of table between that edge and a cable parallel to it differs
    from the mix as much as a cable does; seen from the table beside it, it is the table.
    A cable differs from the table on every side (a window half a window off still holds
    mostly table, the cable being thinner than half a window). Only the directions whose
    estimate differs from the centred one (`TABLE_EDGE_CONTRAST`), is the same further on (not
    a mix across the edge) and has the frame's prevailing table colour (not a large object's,
    an arm whose tool shares it) are asked: on a plain table the centred estimate stands.
    """
    if _plain(table):
        return
    height, width = contrast.shape
    shift = config.background_kernel_px // 2
    # The table: the frame's prevailing background (not a large object beside the cable, an
    # arm, whose colour its tool shares).
    grid = table[::8, ::8]
    prevailing = _median_colour(grid)
    # (dv, du) of one step in each direction, px.
    steps = shift * np.array([(dv, du) for du, dv in _DIRECTIONS])
    # Where any direction is asked, on every 8th pixel (the estimate is smooth at that
    # scale), grown by one step: only weak pixels there are examined. None: a plain table.
    grid_shape = grid.shape[:2]
    rows = np.repeat(np.arange(0, height, 8), grid_shape[1])
    cols = np.tile(np.arange(0, width, 8), grid_shape[0])
    # The estimates gathered a pixel a 4-byte element, the border replicated two steps off.
    padded = _padded(table, 2 * shift)
    seen = _estimate_at(padded, rows, cols, steps)
    scale = _scale(seen)
    centred = np.moveaxis(grid.reshape(-1, 3), -1, 0).astype(np.float32)
    direction, points, seen, scale = _where(_edge(centred[:, None], seen, scale), seen, scale)
    asked = _the_table(
        padded, rows[points], cols[points], steps[direction], seen, scale, prevailing, config
    )
    if not asked.any():
        return
    anywhere = np.zeros(rows.shape, np.uint8)
    anywhere[points[asked]] = 1
    anywhere = cv2.dilate(anywhere.reshape(grid_shape), np.ones((3, 3)))
    near = cv2.resize(anywhere, (width, height), interpolation=cv2.INTER_NEAREST)
    low = config.table_contrast_low
    examined = cv2.findNonZero(cv2.bitwise_and(weak, near))
    if examined is None:
        return
    # Only a pixel near the prevailing colour can match a direction's estimate that has it
    # (`_near_prevailing`): on a real table most weak pixels are cable, far from it. Every
    # weak pixel there has its colour and contrast gathered by flat index (numpy's take: a
    # 3-byte pixel each), cheaper than a pass over the frame to skip some first.
    weak_cols, weak_rows = examined.reshape(-1, 2).T
    index = weak_rows * width + weak_cols
    table_beside = np.square(contrast.reshape(-1).take(index)) < low**2
    colours = _colours_at(smooth, index)
    candidates = np.flatnonzero(_near_prevailing(colours, prevailing, low))
    rows, cols, colours = weak_rows[candidates], weak_cols[candidates], colours[:, candidates]
    # Squared contrasts: (|colour - seen| / (brightness + 20))^2 against the threshold's
    # square. A pixel is dropped when its own is under, or that against a direction's
    # estimate where that direction is asked (the matches are few: asked only at those).
    seen = _estimate_at(padded, rows, cols, steps)
    scale = _scale(seen)
    matches = _squared_contrast(colours[:, None], seen, scale) < low**2
    direction, pixels, seen, scale = _where(matches, seen, scale)
    asked = _edge(_estimate_at(padded, rows[pixels], cols[pixels]), seen, scale)
    asked &= _the_table(
        padded, rows[pixels], cols[pixels], steps[direction], seen, scale, prevailing, config
    )
    table_beside[candidates[pixels[asked]]] = True
    weak[weak_rows[table_beside], weak_cols[table_beside]] = 0


def _where(chosen: np.ndarray, seen: np.ndarray, scale: np.ndarray):
    """(direction, point, estimate `seen` (float32 (3, K)), its `_scale` (K,)) of each True
    of `chosen` ((D, N) bool, directions by points, as `seen` (3, D, N) and `scale`), in
    np.nonzero's order: flat indices, one gather a plane."""
    flat = np.flatnonzero(chosen)
    direction, point = np.divmod(flat, chosen.shape[1])
    return direction, point, seen.reshape(3, -1).take(flat, axis=1), scale.reshape(-1).take(flat)


def _colours_at(image: np.ndarray, index: np.ndarray) -> np.ndarray:
    """(3, K) float32, channels first: the colours of `image` ((H, W, 3) uint8) at the flat
    pixel indices `index` (row * W + column)."""
    pixels = image.reshape(-1, 3).take(index, axis=0)
    return np.ascontiguousarray(pixels.T, dtype=np.float32)


def _near_prevailing(colours: np.ndarray, prevailing: np.ndarray, low: float) -> np.ndarray:
    """Whether each of the `colours` (float32 (3, K)) could match an estimate s that also
    matches the `prevailing` colour p (both under `table_contrast`'s `low`, over s's
    brightness b_s): within `_prevailing_reach` of p. All True when that bounds nothing."""
    reach = _prevailing_reach(prevailing, low)
    if reach is None:
        return np.ones(colours.shape[1], bool)
    return _squared_distance(colours, prevailing[:, None]) < reach * reach


def _prevailing_reach(prevailing: np.ndarray, low: float):
    """How far from the `prevailing` colour p a colour c matching an estimate s that matches
    p can lie (both under `table_contrast`'s `low`, over s's brightness b_s), levels:
    |c - p| < 2 low (b_s + 20) by the triangle inequality, and b_s - b_p <= |s - p| / sqrt(3)
    < low (b_s + 20) / sqrt(3), so |c - p| < 2 low (b_p + 20) / (1 - low / sqrt(3)). A margin
    of 1 % for the float32 rounding of the test it stands for; None when low >= sqrt(3)
    bounds nothing."""
    if low >= 0.99 * math.sqrt(3.0):
        return None
    return 1.01 * 2.0 * low * (float(prevailing.mean()) + 20.0) / (1.0 - low / math.sqrt(3.0))


def _plain(table: np.ndarray) -> bool:
    """Whether no two estimates of `table` can differ by `TABLE_EDGE_CONTRAST` (a plain table:
    no direction is asked). Channel differences are at most the spread of all its levels and
    the brightness at least their minimum, a bound of `_edge`'s measure (a margin of 1 % for
    its float32 rounding); one pass over the table, against about 8 x 3 arithmetic passes over
    the grid estimates that would find no edge."""
    low, high, _, _ = cv2.minMaxLoc(table.reshape(table.shape[0], -1))
    return 3 * (high - low) ** 2 < 0.99 * TABLE_EDGE_CONTRAST**2 * (low + 20) ** 2


def _padded(image: np.ndarray, pad: int):
    """(`image` ((H, W, 3) uint8) with its border replicated `pad` px around, one uint32 a
    BGRA pixel, flat; its padded width; `pad`): what `_estimate_at` gathers from. BGRA first,
    then the border (4-byte pixels replicate faster)."""
    image = cv2.cvtColor(image, cv2.COLOR_BGR2BGRA)
    if pad > 0:
        image = cv2.copyMakeBorder(image, pad, pad, pad, pad, cv2.BORDER_REPLICATE)
    return image.view(np.uint32).reshape(-1), image.shape[1], pad


def _median_colour(image: np.ndarray) -> np.ndarray:
    """(3,) float32: np.median of each channel of `image` ((H, W, 3) uint8), the same number
    by its own arithmetic (the mean of the two middle levels) without its general machinery:
    one partition of the channels' planes."""
    planes = np.moveaxis(image, -1, 0).reshape(3, -1)
    count = planes.shape[1]
    ordered = np.partition(planes, [(count - 1) // 2, count // 2], axis=1)
    return (ordered[:, (count - 1) // 2].astype(np.float32) + ordered[:, count // 2]) / 2


def _estimate_at(padded, rows: np.ndarray, cols: np.ndarray, steps=None) -> np.ndarray:
    """(3, ...) float32, channels first: the colours of the `_padded` image at the pixels
    (`rows`, `cols`), broadcast together, or (3, D, ...) one (dv, du) step of each of `steps`
    ((D, 2) px) from them; off the frame (by at most the padding) that of its nearest border
    pixel. One 4-byte gather a pixel, split into channels by OpenCV (numpy gathers and
    converts 3-byte pixels one by one, at several times the cost)."""
    flat, width, pad = padded
    index = (rows + pad) * width + (cols + pad)
    if steps is not None:
        index = index[None] + (steps[:, 0] * width + steps[:, 1]).reshape(-1, *[1] * index.ndim)
    colours = np.empty((3, index.size), np.float32)
    if index.size:
        planes = cv2.split(flat.take(index).view(np.uint8).reshape(-1, 1, 4))
        for channel in range(3):
            colours[channel] = planes[channel].reshape(-1)
    return colours.reshape(3, *index.shape)


_DIRECTIONS = ((1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1))


def _scale(table: np.ndarray) -> np.ndarray:
    """(mean level + 20)^2 of the estimates `table` (float32 (3, ...), channels first), in
    levels^2: the divisor of `_squared_contrast`, computed once for the several tests against
    the same estimates (the same float32 operations in the same order, the same values)."""
    scale = table[0] + table[1]
    scale += table[2]
    scale /= 3.0
    scale += 20.0
    scale *= scale
    return scale


def _squared_contrast(colours: np.ndarray, table: np.ndarray, scale=None) -> np.ndarray:
    """`table_contrast`'s measure of `colours` against `table` (float32 (3, ...), channels
    first, broadcast together), squared; `scale`: `table`'s `_scale` when already known. Of
    integer (or half-integer) levels, the squares and their sums are exact in float32: a
    pixel's value is the same in any batch or order. In place, a channel at a time (no
    temporaries but one)."""
    squared = _squared_distance(colours, table)
    squared /= _scale(table) if scale is None else scale
    return squared


def _squared_distance(colours: np.ndarray, table: np.ndarray) -> np.ndarray:
    """|colours - table|^2, levels^2 (float32 (3, ...) arrays, channels first, broadcast
    together): the channels' squares summed in their order, computed in place in two
    buffers."""
    squared = np.subtract(colours[0], table[0])
    squared *= squared
    difference = np.subtract(colours[1], table[1])
    difference *= difference
    squared += difference
    np.subtract(colours[2], table[2], out=difference)
    difference *= difference
    squared += difference
    return squared


def _edge(centred, seen, scale=None) -> np.ndarray:
    """Whether the estimates `seen` differ from the `centred` ones (float32 (3, ...)): an edge
    of the table within the window (elsewhere the centred estimate is the table); `scale`:
    `seen`'s `_scale` when already known."""
    return _squared_contrast(centred, seen, scale) >= TABLE_EDGE_CONTRAST**2


def _the_table(padded, rows, cols, step, seen, scale, prevailing, config: VfpConfig):
    """Whether each estimate `seen` (float32 (3, K), its `_scale` (K,)), that of the table
    (`_padded`) one (dv, du) `step` ((K, 2) px) from each pixel (`rows`, `cols`), is the
    table: the same one more step further on (not a mix across an edge) and of the
    prevailing table's colour."""
    further = _estimate_at(padded, rows + 2 * step[:, 0], cols + 2 * step[:, 1])
    plateau = _squared_contrast(further, seen, scale) < TABLE_EDGE_CONTRAST**2
    low = config.table_contrast_low
    return plateau & (_squared_contrast(prevailing[:, None], seen, scale) < low**2)


def _grey_threshold(image: np.ndarray, config: VfpConfig):
    """(mask, cable-dark grey image) of the grey-level methods."""
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if config.dlo_polarity == "light":
        gray = 255 - gray
    if config.presmooth_px > 1:
        k = config.presmooth_px | 1
        gray = cv2.GaussianBlur(gray, (k, k), 0)
    method = config.threshold_method
    if method == "background":
        height, width = gray.shape
        small = cv2.resize(
            gray, (max(1, width // 4), max(1, height // 4)), interpolation=cv2.INTER_AREA
        )
        k = max(3, (config.background_kernel_px // 4) | 1)
        kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (k, k))
        background = cv2.morphologyEx(small, cv2.MORPH_CLOSE, kernel)
        background = cv2.blur(background, (k, k))
        background = cv2.resize(background, (width, height), interpolation=cv2.INTER_LINEAR)
        limit = cv2.convertScaleAbs(background, alpha=1.0 - config.dlo_contrast)
        mask = cv2.compare(gray, limit, cv2.CMP_LE)
    elif method == "fixed":
        _, mask = cv2.threshold(gray, config.dlo_threshold, 255, cv2.THRESH_BINARY_INV)
    elif method == "otsu":
        _, mask = cv2.threshold(gray, 0, 255, cv2.THRESH_BINARY_INV | cv2.THRESH_OTSU)
    else:
        mask = cv2.adaptiveThreshold(
            gray,
            255,
            cv2.ADAPTIVE_THRESH_MEAN_C,
            cv2.THRESH_BINARY_INV,
            config.adaptive_block_px | 1,
            config.adaptive_offset,
        )
    return mask, gray


def _components(mask: np.ndarray, marker_colour: np.ndarray, config: VfpConfig, region=None):
    """(kept mask, pieces): `mask` without the marker colours (and `marker_margin_px` around
    them), its components of at least `min_dlo_area_px`; `region` (slices), when given, holds
    all of `mask` with a pixel to spare (the contours are searched there)."""
    mask = mask.copy()
    # The marker colours grown by the margin, in their box grown by it (zero elsewhere).
    x, y, w, h = cv2.boundingRect(marker_colour)
    if w > 0:
        margin = max(config.marker_margin_px, 0)
        height, width = mask.shape
        box = (
            slice(max(y - margin, 0), min(y + h + margin, height)),
            slice(max(x - margin, 0), min(x + w + margin, width)),
        )
        excluded = marker_colour[box]
        if margin > 0:
            excluded = cv2.dilate(excluded, disc(2 * margin + 1))
        mask[box] &= cv2.bitwise_not(excluded)
    # Components: boxes from the (cheap) outer contours, a component's pixel count being at most
    # its box's area, so small boxes are skipped unread; each remaining one flood-filled from
    # its contour's first pixel in its box (a component lies in its box; about a third of
    # labelling the box), or labels from connectedComponents in the whole frame if that is
    # smaller than the boxes.
    rows, cols = region if region is not None else (slice(None), slice(None))
    contours, _ = cv2.findContours(
        mask[rows, cols],
        cv2.RETR_EXTERNAL,
        cv2.CHAIN_APPROX_SIMPLE,
        offset=(cols.start or 0, rows.start or 0),
    )
    boxes = [(contour, cv2.boundingRect(contour)) for contour in contours]
    boxes = [(contour, box) for contour, box in boxes if box[2] * box[3] >= config.min_dlo_area_px]
    whole = None
    if sum(w * h for _, (_, _, w, h) in boxes) > mask.size:
        whole = cv2.connectedComponents(mask, connectivity=8)[1]
    kept = np.zeros_like(mask)
    pieces = []
    for contour, (x, y, w, h) in boxes:
        u, v = contour[0, 0]
        box = (slice(y, y + h), slice(x, x + w))
        if whole is None:
            filled = mask[box].copy()
            cv2.floodFill(filled, None, (int(u - x), int(v - y)), 128, flags=8)
            piece = filled == 128
        else:
            piece = whole[box] == whole[v, u]
        if np.count_nonzero(piece) >= config.min_dlo_area_px:
            # 255 where the piece is (a boolean's bytes are 0/1): an OR, not a masked store.
            kept[box] |= piece.view(np.uint8) * np.uint8(255)
            pieces.append((box, piece))
    return kept, pieces


def reachable_pieces(pieces, marker_contour: np.ndarray, config: VfpConfig) -> list:
    """The mask pieces the path can reach: those within `max_start_distance_px` of the marker
    and, in turn, those within `gap_bridge_px` of a reachable one (bounding boxes: a lower
    bound of the true distance, so no reachable piece is dropped). Only these are thinned."""
    if not pieces:
        return pieces
    boxes = np.array(
        [(cols.start, rows.start, cols.stop - 1, rows.stop - 1) for (rows, cols), _ in pieces],
        float,
    )

    def gap(box, others):
        """Distance between the box and each of `others`, px (0 when they overlap)."""
        du = np.maximum(0.0, np.maximum(others[:, 0] - box[2], box[0] - others[:, 2]))
        dv = np.maximum(0.0, np.maximum(others[:, 1] - box[3], box[1] - others[:, 3]))
        return np.hypot(du, dv)

    u0, v0 = marker_contour.min(axis=0)
    u1, v1 = marker_contour.max(axis=0)
    reached = gap(np.array([u0, v0, u1, v1]), boxes) <= config.max_start_distance_px
    frontier = list(np.flatnonzero(reached))
    while frontier:
        near = gap(boxes[frontier.pop()], boxes) <= config.gap_bridge_px
        new = np.flatnonzero(near & ~reached)
        reached[new] = True
        frontier.extend(new)
    return [piece for piece, keep in zip(pieces, reached, strict=True) if keep]
