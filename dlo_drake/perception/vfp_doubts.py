"""Doubts about a centreline: the signs that a path through the skeleton may not be the
cable's, so that the VFP raises an error instead of returning confidently wrong points.

- A long branch leaves the path away from its ends (`max_branch_px`): a second cable or an
  object touches it.
- The mask widens along the path (`max_width_ratio` of the cable's median width, over more
  than two widths of arc): the path ran onto the table's edge, a shadow or a blob.
- A bridged gap joins pieces of different colour (`max_bridge_colour_change`) or width: the
  path jumped to another object.
"""

import numpy as np
from scipy.sparse.csgraph import dijkstra

from dlo_drake.perception.vfp_config import VfpConfig
from dlo_drake.perception.vfp_errors import (
    CentrelineJumpError,
    LeavesCableError,
    TouchingObjectError,
)
from dlo_drake.perception.vfp_sampling import arc_length
from dlo_drake.perception.vfp_widths import mask_half_widths


def find_doubt(graph, order, on_bridge, pixels, dlo_mask, image, half_width, config: VfpConfig):
    """(error class, reason) of the first doubt about the path, or None.

    Args:
        graph: the skeleton graph (CSR, edge lengths in px, bridges included, each edge both
            ways: `vfp_path._graph`).
        order: the path's node indices (int array), from the marker.
        on_bridge: per consecutive pair of `order`, whether it is a bridged gap.
        pixels: (K, 2) int (u, v) of the skeleton nodes.
        dlo_mask: (H, W) uint8 cable mask.
        image: (H, W, 3) uint8 BGR frame.
        half_width: the cable's mean half width, px.
        config: the thresholds.
    """
    path = pixels[order]
    arc = arc_length(path)
    # Branches and widening at the ends are the tools there (the marked one, a connector):
    # the path is cut before them (`vfp_path.cut_at_cable_end`).
    reach = max(8.0 * half_width + 10.0, config.end_object_px)
    ends = (arc >= arc[-1] - reach) | (arc <= reach)
    if config.max_branch_px > 0:
        branch = _longest_branch(graph, order, ends)
        if branch > config.max_branch_px:
            return TouchingObjectError, (
                f"a {branch:.0f} px branch leaves the centreline (max_branch_px = "
                f"{config.max_branch_px}): a second cable or an object touches it"
            )
    widths = mask_half_widths(dlo_mask, path)
    if config.max_width_ratio > 0 and len(path) > 10:
        median = max(_median(widths), 1.0)
        wide = (widths > config.max_width_ratio * median + 1.0) & ~ends
        run = _longest_run(wide, arc)
        if run > 4.0 * median + 4.0:
            return LeavesCableError, (
                f"the mask widens from {2 * median:.0f} to {2 * widths[wide].max():.0f} px "
                f"over {run:.0f} px of the centreline (max_width_ratio = "
                f"{config.max_width_ratio}): it may have left the cable"
            )
    # any() first: np.flatnonzero converts the list of flags (~25 us), most paths have no bridge.
    if config.max_bridge_colour_change > 0 and any(on_bridge):
        for k in np.flatnonzero(on_bridge):
            reason = _bridge_mismatch(k, path, arc, widths, image, config)
            if reason is not None:
                return CentrelineJumpError, reason
    return None


def end_jumps(order, on_bridge, pixels, dlo_mask, image, half_width, config: VfpConfig):
    """(first, stop): the path is `order[first:stop]` without the pieces that a bridge joins
    to it across a change of colour or width at its ends (within `end_object_px`): tools at
    the cable's ends (the marked one, a second gripper), not the cable. Such a bridge further
    on is `find_doubt`'s to report."""
    first, stop = 0, len(order)
    if config.max_bridge_colour_change <= 0 or not any(on_bridge):
        return first, stop
    path = pixels[order]
    arc = arc_length(path)
    reach = max(8.0 * half_width + 10.0, config.end_object_px)
    widths = mask_half_widths(dlo_mask, path)
    for k in np.flatnonzero(on_bridge):
        near_start, near_end = arc[k + 1] <= reach, arc[k] >= arc[-1] - reach
        if (near_start or near_end) and _bridge_mismatch(k, path, arc, widths, image, config):
            if near_start:
                first = int(k) + 1
            elif stop == len(order):
                stop = int(k) + 1
    return first, stop


def _bridge_mismatch(k, path, arc, widths, image, config: VfpConfig) -> str | None:
    """Why the bridge from path[k] to path[k + 1] joins pieces of another colour or width,
    or None."""
    before = (arc <= arc[k]) & (arc >= arc[k] - 15.0)
    after = (arc >= arc[k + 1]) & (arc <= arc[k + 1] + 15.0)
    if before.sum() < 3 or after.sum() < 3:
        return None
    colour_a = np.median(image[path[before, 1], path[before, 0]].astype(float), axis=0)
    colour_b = np.median(image[path[after, 1], path[after, 0]].astype(float), axis=0)
    change = np.linalg.norm(colour_a - colour_b) / (0.5 * (colour_a + colour_b).mean() + 20)
    width_a, width_b = np.median(widths[before]), np.median(widths[after])
    ratio = max(width_a, width_b) / max(min(width_a, width_b), 0.5)
    # Half widths are whole pixels or so on a thin cable: a ratio alone means little there.
    wider = ratio > config.max_width_ratio and abs(width_a - width_b) > 1.5
    if change > config.max_bridge_colour_change or wider:
        return (
            f"the centreline jumps a {arc[k + 1] - arc[k]:.0f} px gap at "
            f"({path[k, 0]}, {path[k, 1]}) onto a piece of another colour (change "
            f"{change:.2f}) or width ({2 * width_a:.0f} vs {2 * width_b:.0f} px)"
        )
    return None


def _longest_branch(graph, order, ends) -> float:
    """The longest distance, px, from the path to a skeleton node connected to it, of the
    nodes nearest to a path node outside the `ends` (a mask over `order`)."""
    distance, _, sources = dijkstra(graph, indices=order, min_only=True, return_predecessors=True)
    # A node is reached (finite distance) iff it has a source, a path node; an unreached one's
    # source (-9999) looks up the last entry, False: one gather instead of masks of masks.
    inner = np.zeros(graph.shape[0] + 1, bool)
    inner[order[~ends]] = True
    counted = inner[np.maximum(sources, -1)]
    return float(distance[counted].max()) if counted.any() else 0.0


def _longest_run(flags: np.ndarray, arc: np.ndarray) -> float:
    """The longest arc length, px, over which `flags` holds without a break (the runs' first
    and last points from the flags' steps: a Python loop over the path costs more)."""
    if not flags.any():
        return 0.0  # Most paths: ~20 us less.
    steps = np.diff(np.concatenate([[False], flags, [False]]).astype(np.int8))
    first, last = np.flatnonzero(steps == 1), np.flatnonzero(steps == -1) - 1
    return float((arc[last] - arc[first]).max()) if first.size else 0.0


def _median(values: np.ndarray) -> float:
    """np.median of the 1-D float `values`, in their dtype, without its checks (~9 us less):
    the mean of the two middle values (the one, counted twice, for an odd count)."""
    middle = [(len(values) - 1) // 2, len(values) // 2]
    low, high = np.partition(values, middle)[middle]
    return float((low + high) / 2)
