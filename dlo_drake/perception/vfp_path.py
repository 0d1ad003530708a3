"""The VFP's centreline: thinning, the path through the skeleton from the marker, its
sub-pixel refinement and its two ends (see `dlo_drake.perception.vfp`, steps 3 to 5)."""

import itertools
import math

import cv2
import numpy as np
from scipy.ndimage import median_filter
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, dijkstra
from scipy.spatial import cKDTree

from dlo_drake.perception.vfp_config import THINNING_TYPES, VfpConfig
from dlo_drake.perception.vfp_debug import canvas
from dlo_drake.perception.vfp_doubts import end_jumps, find_doubt
from dlo_drake.perception.vfp_errors import AmbiguousStartError, NoDloError
from dlo_drake.perception.vfp_sampling import arc_length, colours_at, in_mask, unit_normals
from dlo_drake.perception.vfp_segmentation import Marker
from dlo_drake.perception.vfp_thinning import thinned

# Ring of the 8 neighbours (dv, du) in circular order, for the skeleton-end test.
_RING = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))
# Half of the 8-neighbourhood (the other half is the same edges seen from the other end).
_HALF_NEIGHBOURS = ((0, 1), (1, -1), (1, 0), (1, 1))


def thin(pieces, config: VfpConfig):
    """(pixels, half width): the (u, v) of the one-pixel skeleton of the mask pieces as a
    (K, 2) int array, piece by piece (row-major in each), and the cable's half width in px
    (mask area / skeleton length / 2).

    Each piece is thinned as on its own (`vfp_thinning.thinned`: OpenCV's thinning of its
    bounding box), all in one pass over the box of all of them: the thinning reads only a
    pixel's 8 neighbours, and no two pieces (8-connected components) touch.
    """
    if not pieces:
        return np.zeros((0, 2), np.int64), 1.0
    if len(pieces) == 1:
        # One piece: its box is the union's, and the thinning's order is its row-major one.
        (((rows, cols), piece),) = pieces
        vs, us = thinned(piece, THINNING_TYPES[config.thinning])
        pixels = np.column_stack([us + cols.start, vs + rows.start])
        return pixels, max(0.5 * np.count_nonzero(piece) / max(len(pixels), 1), 1.0)
    top = min(rows.start for (rows, _), _ in pieces)
    left = min(cols.start for (_, cols), _ in pieces)
    bottom = max(rows.stop for (rows, _), _ in pieces)
    right = max(cols.stop for (_, cols), _ in pieces)
    union = np.zeros((bottom - top, right - left), bool)
    for (rows, cols), piece in pieces:
        union[rows.start - top : rows.stop - top, cols.start - left : cols.stop - left] |= piece
    vs, us = thinned(union, THINNING_TYPES[config.thinning])
    vs += top
    us += left
    # Each piece's skeleton pixels, picked from the (few) skeleton pixels rather than its box's.
    pixels = []
    for (rows, cols), piece in pieces:
        inside = np.flatnonzero(
            (vs >= rows.start) & (vs < rows.stop) & (us >= cols.start) & (us < cols.stop)
        )
        inside = inside[piece[vs[inside] - rows.start, us[inside] - cols.start]]
        pixels.append(np.column_stack([us[inside], vs[inside]]))
    pixels = np.concatenate(pixels)
    # The union's area is the pieces' total: they are disjoint.
    return pixels, max(0.5 * np.count_nonzero(union) / max(len(pixels), 1), 1.0)


def trace(pixels, half_width, marker: Marker, dlo_mask, gray, table, image, config: VfpConfig):
    """Order the skeleton `pixels` (K, 2) into the centreline from the marker; with a `table`
    estimate (BGR), cut it where the cable ends (`cut_at_cable_end`); cut it where it runs out
    of the frame (`cut_at_frame_border`).

    Returns (path (M, 2) float, number of gaps bridged on it).

    Raises:
        NoDloError: no skeleton, or none near the marker.
        DoubtfulCentrelineError: the path may not be the cable's (`find_doubt`).
    """
    contour, marker_mask = marker.contour, marker.mask
    if len(pixels) == 0:
        raise NoDloError(
            "no cable centreline: the cable mask thinned to nothing",
            canvas(image, marker_mask=marker_mask, dlo_mask=dlo_mask, message="no centreline"),
        )
    count = len(pixels)
    rows, cols, weights, ends = _skeleton_edges(pixels)
    graph = _graph(rows, cols, weights, count)
    # Undirected: the pieces labelled in the order of their first nodes, as on the edges given once.
    _, component = connected_components(graph, directed=False)
    bridges = _bridges(pixels, component, ends, config)
    if bridges:
        b_rows, b_cols, b_weights = zip(*bridges, strict=True)
        rows = np.concatenate([rows, b_rows])
        cols = np.concatenate([cols, b_cols])
        weights = np.concatenate([weights, b_weights])
        graph = _graph(rows, cols, weights, count)
        _, component = connected_components(graph, directed=False)
    bridge_set = {frozenset((a, b)) for a, b, _ in bridges}

    # Start: of the skeleton pieces (bridges joined) that come within max_start_distance_px of
    # the marker's boundary the largest, and its pixel nearest the marker. Distances only of
    # the pixels in the marker's box grown by the reach (the others are farther): inf there.
    reach = config.max_start_distance_px
    inside = (pixels >= contour.min(axis=0) - reach) & (pixels <= contour.max(axis=0) + reach)
    around = np.flatnonzero(inside.all(axis=1))
    distance = np.full(count, np.inf)
    distance[around] = _nearest_distances(pixels[around], contour)
    near = np.flatnonzero(distance <= reach)
    if near.size == 0:
        raise NoDloError(
            f"no cable starts at the marker: the nearest centreline pixel is "
            f"{_nearest_distances(pixels, contour).min():.1f} px from it, more than "
            f"max_start_distance_px = {reach}",
            canvas(
                image,
                marker_mask=marker_mask,
                dlo_mask=dlo_mask,
                skeleton_px=pixels,
                message="no DLO at the marker",
            ),
        )
    piece = _start_piece(component, near, distance, reach)
    if piece is None:
        raise AmbiguousStartError(
            "doubtful centreline: two pieces of skeleton start at the marker about as close "
            "to it: which one is the cable is unknown",
            canvas(
                image,
                marker_mask=marker_mask,
                dlo_mask=dlo_mask,
                skeleton_px=pixels,
                message="doubtful: two pieces start at the marker",
            ),
        )
    near = near[component[near] == piece]
    start = int(near[np.argmin(distance[near])])
    order = _longest_path(graph, start)
    if bridge_set:
        on_bridge = [frozenset(pair) in bridge_set for pair in itertools.pairwise(order.tolist())]
    else:
        on_bridge = [False] * (len(order) - 1)
    first, stop = end_jumps(order, on_bridge, pixels, dlo_mask, image, half_width, config)
    order, on_bridge = order[first:stop], on_bridge[first : stop - 1]
    raw = pixels[order].astype(float)
    doubt = find_doubt(graph, order, on_bridge, pixels, dlo_mask, image, half_width, config)
    if doubt is not None:
        error_class, reason = doubt
        raise error_class(
            f"doubtful centreline: {reason}",
            canvas(
                image,
                marker_mask=marker_mask,
                dlo_mask=dlo_mask,
                skeleton_px=pixels,
                path_px=raw,
                message=f"doubtful: {reason}"[:70],
            ),
        )
    if any(on_bridge):
        # Drop the skeleton's end artefacts (hooks, forks) next to each bridged gap, so that the
        # path crosses the gap on a straight line between clean stretches of centreline.
        arc = arc_length(raw)
        keep = np.ones(len(raw), bool)
        trim = half_width + 2.0
        for k in np.flatnonzero(on_bridge):
            keep &= ~((arc > arc[k] - trim) & (arc < arc[k + 1] + trim))
        keep[[0, -1]] = True
        raw = raw[keep]
    gaps = int(sum(on_bridge))
    path = _smooth(_resample(raw, 1.0), config.path_smoothing_px)
    # Where the cable runs out of view (the path is cut there at the end) its end is not seen.
    out_of_view = len(cut_at_frame_border(path, half_width, image.shape)) < len(path)
    cut = False
    if table is not None and config.cut_at_cable_end:
        whole = len(path)
        path = cut_at_cable_end(path, image, table, half_width, config.end_object_px)
        cut = len(path) < whole
    if table is not None:
        path = _onto_cable_at_start(path, image, table, half_width, config)
    if config.refine_centreline:
        path = _refine_centreline(path, half_width, gray, config)
    path = straighten_end(path, config)
    # Cut before an object, the path ends where the cable meets it, not the table; out of
    # view, where the frame's border cuts it.
    if table is not None and config.place_far_end and not cut and not out_of_view:
        path = place_far_end(path, image, table, half_width, config.far_end_inset_widths)
    path = _attach_start(path, marker, image, half_width, config)
    return cut_at_frame_border(path, half_width, image.shape), gaps


def _skeleton_edges(pixels) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(rows, cols, weights, ends): the 8-neighbour edges of the (K, 2) skeleton `pixels`,
    each once (node rows[i] - node cols[i], weights[i] px long), and the skeleton's ends (the
    nodes whose neighbours form one contiguous run around them, or none)."""
    count = len(pixels)
    # The pixels' positions over the skeleton's bounding box, with a one-pixel border,
    # flattened: a neighbour is then a fixed offset away, found by bisection in the sorted
    # positions (an array over the whole box costs more in its pages than the search).
    us, vs = (pixels - (pixels.min(axis=0) - 1)).T
    width = int(us.max()) + 2
    at = vs * width + us
    by_position = np.argsort(at)
    positions = at[by_position]
    rows, cols, weights, around = [], [], [], {}
    for dv, du in _HALF_NEIGHBOURS:
        wanted = at + (dv * width + du)
        slot = np.minimum(np.searchsorted(positions, wanted), count - 1)
        ok = positions[slot] == wanted
        rows.append(np.flatnonzero(ok))
        cols.append(by_position[slot[ok]])
        weights.append(np.full(ok.sum(), math.hypot(dv, du)))
        # Whether each pixel has a neighbour that way, and (the same edges) the opposite way.
        around[dv, du] = ok
        around[-dv, -du] = np.zeros(count, bool)
        around[-dv, -du][cols[-1]] = True
    # Ends: per direction (a roll over a last axis of 8 costs more), the starts of runs.
    ring = [around[step] for step in _RING]
    runs = sum((ring[k] & ~ring[k - 1]).astype(np.uint8) for k in range(len(_RING)))
    ends = np.flatnonzero(runs <= 1)
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(weights), ends


def cut_at_frame_border(path: np.ndarray, half_width: float, shape) -> np.ndarray:
    """`path` up to where it first comes within the cable's half width (+ 2 px) of the
    border of a frame of `shape` (after leaving it near the marker): there the cable runs
    out of view, and a path on along the border follows the part of it still in the frame,
    off its centreline."""
    height, width = shape[:2]
    margin = half_width + 2.0
    u, v = path[:, 0], path[:, 1]
    near = np.minimum(np.minimum(u, v), np.minimum(width - 1 - u, height - 1 - v)) <= margin
    clear = np.flatnonzero(~near)
    if clear.size == 0:
        return path
    after = np.flatnonzero(near[clear[0] :])
    return path if after.size == 0 else path[: clear[0] + after[0] + 1]


def _graph(rows, cols, weights, count: int) -> csr_matrix:
    """The skeleton graph over `count` nodes, edges rows[i] - cols[i] of length weights[i] px
    (each given once), stored both ways for scipy's directed routines, which then find what
    its undirected ones find without the transpose they build at each call (~40 us).

    Each row holds the edges given from its node, then those given to it, each sorted by the
    other node: the order in which the undirected routines scan coo_matrix(...).tocsr()'s
    rows and its transpose's, on which Dijkstra's ties depend.
    """
    tails, heads = np.concatenate([rows, cols]), np.concatenate([cols, rows])
    given_to = np.repeat([0, 1], len(rows))
    order = np.argsort((2 * tails + given_to) * count + heads)
    indptr = np.concatenate([[0], np.cumsum(np.bincount(tails, minlength=count))])
    return csr_matrix(
        (
            np.concatenate([weights, weights])[order],
            heads[order].astype(np.int32),
            indptr.astype(np.int32),
        ),
        shape=(count, count),
    )


def _longest_path(graph, start: int) -> np.ndarray:
    """The node indices (int) of the longest shortest path from `start` (Dijkstra, directed:
    `graph` holds each edge both ways, `_graph`)."""
    lengths, predecessors = dijkstra(graph, indices=start, return_predecessors=True)
    lengths[~np.isfinite(lengths)] = -1.0
    node = int(np.argmax(lengths))
    predecessor = predecessors.tolist()  # Python ints: a fast walk back along the path.
    order = [node]
    while node != start:
        node = predecessor[node]
        order.append(node)
    return np.array(order[::-1])  # An array: the callers index arrays with it.


def _nearest_distances(points, contour) -> np.ndarray:
    """(N,) each of the (N, 2) `points`' distance, px, to the nearest of the (C, 2) `contour`'s
    points: all N x C pairs at once (cKDTree's distances: the square root of the least of the
    same sums of squares; for the marker's few contour points a tree costs more to build)."""
    du = points[:, 0, None] - contour[None, :, 0]
    dv = points[:, 1, None] - contour[None, :, 1]
    return np.sqrt((du * du + dv * dv).min(axis=1))


def _start_piece(component, near, distance, reach: float) -> int | None:
    """The skeleton piece the path starts on: of the pieces with pixels `near` the marker
    (within `reach` px) and at least `reach` pixels long, the nearest to it (the largest if
    none is that long); None when a second such piece comes within 5 px as close."""
    sizes = np.bincount(component)
    pieces = np.unique(component[near])
    long = pieces[sizes[pieces] >= reach]
    if long.size == 0:
        return int(pieces[np.argmax(sizes[pieces])])
    closest = np.array([distance[near[component[near] == p]].min() for p in long])
    order = np.argsort(closest)
    if len(order) > 1 and closest[order[1]] < closest[order[0]] + 5.0:
        return None
    return int(long[order[0]])


def _bridges(pixels, component, ends, config: VfpConfig) -> list[tuple[int, int, float]]:
    """Graph edges (a, b, length) between facing skeleton ends of different pieces."""
    if config.gap_bridge_px <= 0 or len(ends) < 2:
        return []
    end_points = pixels[ends].astype(float)
    pairs = cKDTree(end_points).query_pairs(config.gap_bridge_px, output_type="ndarray")
    pairs = pairs[component[ends[pairs[:, 0]]] != component[ends[pairs[:, 1]]]]
    if len(pairs) == 0:
        return []
    tree = cKDTree(pixels)
    cos_limit = math.cos(math.radians(config.gap_bridge_angle_deg))
    outward = {}
    for e in np.unique(pairs):
        # The end's direction from the skeleton 3-12 px back (thinning leaves hooks at ends).
        node = ends[e]
        near = np.array(tree.query_ball_point(pixels[node], 12.0), dtype=np.int64)
        near = near[component[near] == component[node]]
        far = np.linalg.norm(pixels[near] - pixels[node], axis=1) >= 3.0
        if far.any():
            near = near[far]
        out = pixels[node] - pixels[near].mean(axis=0)
        norm = np.linalg.norm(out)
        outward[e] = out / norm if norm > 0.5 else None
    bridges = []
    for a, b in pairs:
        gap = end_points[b] - end_points[a]
        length = float(np.linalg.norm(gap))
        if length > 2.5:
            direction = gap / length
            out_a, out_b = outward[a], outward[b]
            if out_a is None or out_b is None:
                continue
            if out_a @ direction < cos_limit or -(out_b @ direction) < cos_limit:
                continue
        bridges.append((int(ends[a]), int(ends[b]), length))
    return bridges


def _refine_centreline(path, half_width, gray, config: VfpConfig) -> np.ndarray:
    """Move each path point across the cable to the midpoint of the cable's two edges.

    A one-pixel skeleton cannot be centred on a cable of even pixel width. The grey profile
    along the path's normal (over the cable's half width `half_width` plus a margin) locates
    both edges to a fraction of a pixel (`cable_edges`). Where one edge is missing within
    reach (a spur, an object touching the cable) the other edge and the cable's median width
    place the centre; where both are, the point stays where the skeleton put it.
    """
    if len(path) < 5:
        return path
    left_edge, right_edge, has_left, has_right, normal = cable_edges(path, half_width + 2.5, gray)
    both = has_left & has_right
    shift = np.zeros(len(path))
    shift[both] = 0.5 * (left_edge + right_edge)[both]
    if both.sum() >= 5:
        # Where one edge is hidden (a spur, an object touching the cable) the other one and the
        # cable's median width place the centre.
        width = float(_median((right_edge - left_edge)[both]))
        only_left, only_right = has_left & ~has_right, has_right & ~has_left
        shift[only_left] = left_edge[only_left] + 0.5 * width
        shift[only_right] = right_edge[only_right] - 0.5 * width
    shift = np.where(np.isfinite(shift), np.clip(shift, -1.5, 1.5), 0.0)
    return _smooth(path + shift[:, None] * normal, config.path_smoothing_px)


def cable_edges(path: np.ndarray, reach: float, gray: np.ndarray):
    """The cable's two edges across each path point, from the grey profile along the normal.

    An edge is where the darkness below the table level (the profile's mean over its outer
    1.5 px on the lighter side) falls to half its value at the centre, found outward from
    the centre and interpolated linearly between samples 0.5 px apart. A shadow or a halo
    fainter than half the cable's contrast does not move it, unlike a mask's border.

    Args:
        path: (M, 2) the path (u, v), px.
        reach: how far to look on each side of the path, px.
        gray: (H, W) the cable-dark image (the cable darker than the table).

    Returns:
        (left, right, has_left, has_right, normal): the signed offsets of the two edges along
        the unit normals `normal` (M, 2), px, and whether each was found (the centre at least
        4 grey levels darker than the table, the edge within `reach`).
    """
    step = 0.5
    offsets = np.arange(-reach, reach + 1e-9, step)
    normal_u, normal_v = unit_normals(path)
    # The samples' u and v apart (numpy's inner loops over the offsets, not over 2 coordinates),
    # in place (a fresh (M, K) float array costs more in its pages than the sum).
    samples_u = offsets * normal_u[:, None]
    samples_u += path[:, :1]
    samples_v = offsets * normal_v[:, None]
    samples_v += path[:, 1:]
    profile = cv2.remap(
        np.asarray(gray, np.float32),
        samples_u.astype(np.float32),
        samples_v.astype(np.float32),
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REPLICATE,
    )
    # The means over 3 samples as np.mean's (float32 sums in order, divided by an intp 3 in
    # float64, then rounded to float32); the larger of two after the division, as before it
    # (the division is monotonic).
    lighter = np.maximum(
        profile[:, 0] + profile[:, 1] + profile[:, 2],
        profile[:, -3] + profile[:, -2] + profile[:, -1],
    )
    table = np.true_divide(lighter, np.intp(3), out=lighter, casting="unsafe")
    darkness = table[:, None] - profile
    middle = len(offsets) // 2
    half = np.maximum(darkness[:, middle - 1], darkness[:, middle])  # Cheaper than .max().
    np.maximum(half, darkness[:, middle + 1], out=half)
    half *= 0.5
    below = darkness < half[:, None]
    # Nearest sample below half darkness on each side of the middle, then the crossing between
    # it and its inner neighbour by linear interpolation.
    left_below = below[:, middle - 1 :: -1]
    right_below = below[:, middle + 1 :]
    left = middle - 1 - left_below.argmax(axis=1)
    right = middle + 1 + right_below.argmax(axis=1)
    dark = half > 4.0
    has_left = left_below.any(axis=1) & dark
    has_right = right_below.any(axis=1) & dark
    flat, starts = darkness.ravel(), np.arange(0, darkness.size, darkness.shape[1])

    def crossing(outer, inner):
        d_out, d_in = flat[starts + outer], flat[starts + inner]  # Cheaper than 2-D gathers.
        with np.errstate(invalid="ignore", divide="ignore"):
            fraction = np.clip((half - d_out) / (d_in - d_out), 0.0, 1.0)
        return offsets[outer] + fraction * (offsets[inner] - offsets[outer])

    left_edge = crossing(left, np.minimum(left + 1, middle))
    right_edge = crossing(right, np.maximum(right - 1, middle))
    return left_edge, right_edge, has_left, has_right, np.column_stack([normal_u, normal_v])


def _resample(path: np.ndarray, step: float) -> np.ndarray:
    """The polyline `path` resampled at `step` px of arc length (ends kept)."""
    arc = arc_length(path)
    if arc[-1] <= step:
        return path[[0, -1]] if len(path) > 1 else path
    s = np.append(np.arange(0.0, arc[-1], step), arc[-1])
    return np.column_stack([np.interp(s, arc, path[:, 0]), np.interp(s, arc, path[:, 1])])


def _smooth(path: np.ndarray, half_width: float) -> np.ndarray:
    """Moving average along the path, the window shrinking symmetrically at the two ends."""
    h = int(round(half_width))
    if h <= 0 or len(path) < 3:
        return path
    count = len(path)
    h = min(h, (count - 1) // 2)
    cumulative = np.vstack([np.zeros((1, 2)), np.cumsum(path, axis=0)])
    # The full windows by slices, the h shrunk ones at each end apart (cheaper than gathers).
    smooth = np.empty_like(path)
    smooth[h : count - h] = (cumulative[2 * h + 1 :] - cumulative[: count - 2 * h]) / (2 * h + 1)
    for k in range(h):
        smooth[k] = (cumulative[2 * k + 1] - cumulative[0]) / (2 * k + 1)
        smooth[count - 1 - k] = (cumulative[count] - cumulative[count - 2 * k - 1]) / (2 * k + 1)
    return smooth


def cut_at_cable_end(path, image, table, half_width: float, zone_px: float):
    """The path up to where the cable ends, before an object at its far end (a ferrule, a
    connector's boot, bare wire, a tool) that segments with it.

    In the path's last `zone_px` (at least `8 * half_width + 10`) px, the cable's colour and
    width across the path (`_cross_section`: the colour weighted by the cable's share of each
    sample, the width its integral, so a two-tone cable's stripe drifting across it moves
    neither much; the colour then a running median over 2 half widths + 3 px of arc) are
    compared with the cable's: its colours along the rest of the path (a striped cable's
    colours, a slow change of light along it are the cable's) and its median width over the
    30 px before that stretch. The path is cut where an object begins, over 3 px in a row: a
    colour off the cable's median over those 30 px by over a limit (a third of the
    cable-table contrast and 6 times the colour's median spread there), or off the mixes of
    that colour with the table's and black by over a sixth of the contrast (and 6 times that
    distance's median there; `_off_mixes`: a change of hue, which neither the cable's blurred
    edges nor its shading make), that the rest of the
    cable does not show (none within a third of the limit over 2 widths of arc or more), or
    the width off by over a third (and 1 px, and 6 times its median spread there). The path's
    last pixel is spared: a mask's skeleton ends about half a width inside the mask, so the
    path's own end still lies on the cable, and an object there as short as a cable's width
    (a ferrule) is still seen. A point whose cross-section the frame's border cuts off is
    judged on neither (its colour and width are a part of the cable's).
    """
    arc = arc_length(path)
    zone_start = arc[-1] - max(8.0 * half_width + 10.0, zone_px)
    fade_start = arc[-1] - 1.0
    before = (arc >= zone_start - 30.0) & (arc < zone_start)
    if zone_start < 20.0 or before.sum() < 10:
        return path
    window = int(2 * half_width + 3) | 1
    reach = 2.0 * half_width + 3.0
    normals = np.array(unit_normals(path))
    # The tests read the colours and widths from the 30 px `before` on, and their running
    # medians half a window before those: the cross-sections from there (`lo`) on, those of
    # the path's start only where the cable's colours along the path are asked (below). Each
    # point's cross-section is its own (the same values, however many are taken at once).
    first = int(np.argmax(before))
    lo = max(first - window // 2, 0)
    before, tables = before[lo:], colours_at(table, path[lo:])
    raw, widths, framed, level = _cross_section(
        path[lo:], normals[:, lo:], image, tables, reach, before=before
    )
    # Indices from `lo` on from here (the running median's right from `first` on).
    colours = _running_median(raw, window)
    cable = _median(colours[before])
    table_bgr = _median(tables[before])
    contrast = float(np.linalg.norm(cable - table_bgr))
    if contrast < 10.0:
        return path
    # A colour change counts when it exceeds a third of the contrast and 6 times the colour's
    # own spread along the cable before (its median distance from the cable's colour: shading
    # and highlights on a cable about as light as the table).
    spread = float(_median(np.linalg.norm(colours[before] - cable, axis=1)))
    limit = max(contrast / 3.0, 6.0 * spread)
    # Only the zone's points can be cut at (the last is spared): the tests below only there.
    zone = np.flatnonzero((arc[lo:] >= zone_start) & (arc[lo:] < fade_start))
    if zone.size < 3:
        return path
    distance = np.linalg.norm(colours[zone] - cable, axis=1)
    # A change of hue counts from a sixth of the contrast (and 6 times its spread before): a mix of
    # the cable's colour with the table's (its blurred edges) or with black (its shading) has
    # none, a blue collar on a black cable does.
    hue = _off_mixes(colours, cable, table_bgr)
    hue_limit = max(contrast / 6.0, 6.0 * float(_median(hue[before])))
    # Where the frame's border cuts the cross-section off, its colour is a part of the cable's.
    other = ((distance > limit) | (hue[zone] > hue_limit)) & framed[zone]
    # A colour is the cable's where the cable shows one within a third of the limit of it
    # over 2 widths of arc or more (a striped cable's colours, a slow change of light along
    # it); a glare or a stain a few pixels long does not make an object's colour the cable's.
    # Each point's count is its own query: only the points off in colour are asked.
    if other.any():
        # The cable's colours: along the path from a window past the marker to the zone.
        along = colours
        if lo > 0:
            head_tables = colours_at(table, path[:lo])
            head, *_ = _cross_section(
                path[:lo], normals[:, :lo], image, head_tables, reach, level=level
            )
            along = _running_median(np.vstack([head, raw]), window)
        reference = along[(arc >= window) & (arc < zone_start)]
        seen = cKDTree(reference).query_ball_point(
            colours[zone[other]], limit / 3.0, return_length=True
        )
        other[other] = seen < max(4.0 * half_width, 5.0)
    # The widths' running median over 5 points (the ends repeated beyond them), from the 30 px
    # before the zone on.
    first = int(np.argmax(before))
    windows = np.arange(first, len(widths))[:, None] + np.arange(-2, 3)
    widths = _nanmedian_rows(widths[np.clip(windows, 0, len(widths) - 1)])
    measured = before[first:] & np.isfinite(widths)
    if measured.sum() < 5:
        return path
    width = max(float(_median(widths[measured])), 1.0)
    # As for the colour: a width change counts when it also exceeds 6 times the width's own
    # spread there (its median distance from the cable's width).
    width_spread = float(_median(np.abs(widths[measured] - width)))
    with np.errstate(invalid="ignore"):
        wider = np.abs(widths[zone - first] - width) > max(width / 3.0, 1.0, 6.0 * width_spread)
    # The zone is one run of points: a run of 3 bad ones in it is one in the path.
    bad = other | wider
    run = bad[:-2] & bad[1:-1] & bad[2:]
    if not run.any():
        return path
    return path[: lo + int(zone[0] + np.argmax(run)) + 1]


def _nanmedian_rows(rows: np.ndarray) -> np.ndarray:
    """(M,) each row's median of its non-NaN values, NaN where all are (np.nanmedian's value,
    the mean of the two middle ones for an even count, without its masked arrays' cost)."""
    ordered = np.sort(rows, axis=1)  # NaNs last.
    count = np.count_nonzero(~np.isnan(rows.T), axis=0)  # Along the rows: cheaper.
    index = np.arange(len(rows))
    return (ordered[index, (count - 1) // 2] + ordered[index, count // 2]) / 2.0


def _off_mixes(colours, cable, table) -> np.ndarray:
    """(M,) each of the `colours` (M, 3) BGR's distance from the mixes of the `cable`'s colour
    with the `table`'s and with black: from the plane through the cable's colour along the two
    directions, or from the line to the table's where the way to black is within 20 grey levels
    of that line (a black or grey cable on a grey table)."""
    off = colours - cable
    to_table = (table - cable) / max(float(np.linalg.norm(table - cable)), 1e-9)
    to_black = -cable - (-cable @ to_table) * to_table
    directions = [to_table]
    if np.linalg.norm(to_black) > 20.0:
        directions.append(to_black / np.linalg.norm(to_black))
    for direction in directions:
        off = off - (off @ direction)[:, None] * direction
    return np.linalg.norm(off, axis=1)


def _cross_section(
    path, normals, image, tables, reach: float, before=None, level=None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(colours (M, 3), half widths (M,) px, framed (M,) bool, level): the cable's colour and
    half width across each path point, from the colours along the normal (`normals` (2, M),
    `unit_normals`'; samples 0.5 px apart, `reach` px each side), and whether the frame holds
    its cross-section whole.

    Each sample's share of the cable is its colour's distance from the table's there (`tables`
    (M, 3), the table estimate at the path) over the `level`: half the cable's at the path
    (its median over the points `before`; or as given), at most 1. The cross-section is the
    run of samples around the path with a share of 0.35 or more (a fainter shadow, the
    table's noise end it); the half width is half the integral of the shares over it
    (blurred edges count as far as they reach), the colour their share-weighted mean. A
    stripe of a two-tone cable drifting across it, a highlight narrower than the cable barely
    move either; an object across the cable's width does. The width is NaN where the path's
    own point is fainter than the level. Samples off the frame are not the cable's: where one
    ends the run (the frame's border cuts the cable's cross-section off), the point is not
    `framed` and its width is NaN. Each point's values depend on its own samples only.
    """
    step = 0.5
    offsets = np.arange(-reach, reach + 1e-9, step)
    # Per coordinate and per channel: numpy's broadcasting over a last axis of 2 or 3 costs more
    # than the arithmetic (here the first axis is the coordinate's). In place where it can be:
    # each fresh (M, K) float array costs more in its memory's pages than the arithmetic too.
    coordinates = offsets * normals[:, :, None]  # (2, M, K) u and v.
    coordinates += path.T[:, :, None]
    u, v = coordinates
    outside = _off_frame(u, v, image.shape)
    maps = coordinates.astype(np.float32)
    image_at = cv2.remap(image, maps[0], maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    # The uint8 planes as they are: numpy casts them to float exactly in each operation.
    channels = cv2.split(image_at)
    scratch, contrast = u, v  # Free after the remap: the differences and the products reuse them.
    np.subtract(channels[0], tables[:, 0, None], out=contrast)
    contrast *= contrast
    for c in (1, 2):
        np.subtract(channels[c], tables[:, c, None], out=scratch)
        scratch *= scratch
        contrast += scratch
    np.sqrt(contrast, out=contrast)
    middle = len(offsets) // 2
    centre = np.maximum(contrast[:, middle - 1], contrast[:, middle])  # Cheaper than .max().
    np.maximum(centre, contrast[:, middle + 1], out=centre)
    if level is None:
        level = max(0.5 * float(_median(centre[before])), 1e-9)
    share = np.minimum(np.divide(contrast, level, out=contrast), 1.0, out=contrast)
    # The run of samples around the middle with a share of 0.35 or more, on each side, in the
    # frame: where the frame's border ends it, the cable's width there is not seen.
    on = share >= 0.35
    if outside is not None:
        on &= ~outside
    right, left = _run_ends(on, middle)
    # Strictly between left and right, by rows of a (K + 1, K) table (cheaper than comparing
    # each sample): its row r holds the columns before r.
    preceding = np.arange(len(offsets)) < np.arange(len(offsets) + 1)[:, None]
    inside = preceding[right] & (~preceding)[left + 1]
    framed = np.ones(len(path), bool) if outside is None else ~_run_meets(outside, right, left)
    weight = np.multiply(share, inside, out=share)  # The share inside, 0 outside.
    total = weight.sum(axis=1)
    off = total == 0.0
    weight[off, middle] = 1.0  # Off the cable: the path point's own colour.
    colours = np.column_stack(
        [np.multiply(weight, plane, out=scratch).sum(axis=1) for plane in channels]
    )
    colours /= np.where(off, 1.0, total)[:, None]  # The weights' sums.
    widths = np.where((centre >= level) & framed, 0.5 * step * total, np.nan)
    return colours, widths, framed, level


def _off_frame(u: np.ndarray, v: np.ndarray, shape) -> np.ndarray | None:
    """(M, K) whether each (u, v) sample lies off the frame of an image of `shape`, or None
    where none does. Along each row u and v are monotonic (a rounded product and sum of a
    monotonic offset), so only the rows with an end off the frame are tested whole."""
    height, width = shape[:2]
    ends_u, ends_v = u[:, :: u.shape[1] - 1], v[:, :: v.shape[1] - 1]  # Views: columns 0, K - 1.
    if (
        ends_u.min() >= 0.0
        and ends_v.min() >= 0.0
        and ends_u.max() <= width - 1.0
        and ends_v.max() <= height - 1.0
    ):
        return None
    near = np.flatnonzero(
        ((ends_u < 0.0) | (ends_v < 0.0) | (ends_u > width - 1.0) | (ends_v > height - 1.0)).any(
            axis=1
        )
    )
    outside = np.zeros(u.shape, bool)
    near_u, near_v = u[near], v[near]
    outside[near] = (near_u < 0.0) | (near_v < 0.0)
    outside[near] |= (near_u > width - 1.0) | (near_v > height - 1.0)
    return outside


def _run_ends(on: np.ndarray, middle: int) -> tuple[np.ndarray, np.ndarray]:
    """(right, left), each (M,): the first column past each row's run of `on` samples around
    column `middle` on either side (the middle's own where it is not on)."""
    rows = np.arange(len(on))
    ahead = on[:, middle:]
    behind = on[:, middle::-1]
    # argmin: each row's first off sample, or 0 where all are on (then the sample there is on).
    right = ahead.argmin(axis=1)
    right += ahead[rows, right] * ahead.shape[1]
    left = behind.argmin(axis=1)
    left += behind[rows, left] * behind.shape[1]
    return middle + right, middle - left


def _run_meets(outside: np.ndarray, right: np.ndarray, left: np.ndarray) -> np.ndarray:
    """(M,) whether each row's run ends, on either side, at a sample `outside` the frame (at
    column `right` or `left`, past it)."""
    rows = np.arange(len(outside))
    meets = np.zeros(len(outside), bool)
    ahead, behind = right < outside.shape[1], left >= 0
    meets[ahead] |= outside[rows[ahead], right[ahead]]
    meets[behind] |= outside[rows[behind], left[behind]]
    return meets


def _median(values: np.ndarray):
    """np.median(values, axis=0): the same values (the middle one, or the mean of the two, of
    each column; NaN where it has a NaN) by a sort, cheaper than numpy's partition and checks
    for the few tens of values of a path's stretch."""
    ordered = np.sort(values, axis=0)  # NaNs last.
    middle = len(ordered) // 2
    median = ordered[middle] if len(ordered) % 2 else (ordered[middle - 1] + ordered[middle]) / 2.0
    return np.where(np.isnan(ordered[-1]), np.nan, median)


def _running_median(values: np.ndarray, window: int) -> np.ndarray:
    """(M, C) per-column running median over an odd `window` of rows, the first and last rows
    repeated beyond the ends (scipy's 1-D median filter: the middle value, as np.median's).

    One filter over the columns laid end to end, each with its end rows repeated half a window
    beyond it: each kept point's window holds the values of its column's own, cheaper than a
    filter per column."""
    count, half = len(values), window // 2
    padded = np.empty((values.shape[1], count + 2 * half))
    padded[:, half : half + count] = values.T
    padded[:, :half] = values[0, :, None]
    padded[:, half + count :] = values[-1, :, None]
    filtered = median_filter(padded.ravel(), window, mode="nearest").reshape(padded.shape)
    return np.ascontiguousarray(filtered[:, half : half + count].T)


def straighten_end(path: np.ndarray, config: VfpConfig) -> np.ndarray:
    """Replace the path's last `end_fit_skip_px` by the straight continuation, as long, of the
    line fitted to the `end_fit_length_px` before them.

    A one-pixel skeleton ends in a hook about the cable's half width long (the thinning of a
    round end keeps an off-axis pixel), which the refinement across the cable cannot centre
    there; the far end is found along the cable's own line instead.
    """
    arc = arc_length(path)
    skip = config.end_fit_skip_px
    cut = arc[-1] - skip
    window = (arc >= cut - config.end_fit_length_px) & (arc < cut)
    if skip <= 0 or window.sum() < 5:
        return path
    fit = path[window]
    _, _, vt = np.linalg.svd(fit - fit.mean(axis=0))
    direction = vt[0] if vt[0] @ (fit[-1] - fit[0]) > 0 else -vt[0]
    kept = path[arc < cut]
    steps = np.append(
        np.arange(1.0, arc[-1] - arc[len(kept) - 1], 1.0), arc[-1] - arc[len(kept) - 1]
    )
    return np.vstack([kept, kept[-1] + steps[:, None] * direction])


def place_far_end(path, image, table, half_width: float, inset_widths: float = 0.5) -> np.ndarray:
    """The path shortened along its end's line to `inset_widths` of the cable's width inside
    the cable's visible end; with 0.5, to the end of the centreline, where the medial axis of
    the cable's outline ends (the centre of the end's inscribed circle; a drawn cable's last
    point, at the centre of its round cap).

    The visible end is where the cable's share of the colour along that line (the colour
    less the `table` estimate's, projected on the cable's median colour over the path's last
    20 px less the table's) falls to one half, searched from `3 * half_width + 3` px back
    from the path's end to as far beyond it (sub-pixel, linear between samples 0.25 px
    apart). The width is the image's own there (`cable_edges` on those shares across
    the path), so a mask grown by blur, a halo or a shadow does not set it. The path is never
    extended (a skeleton of the mask cannot end short of the cable but on an object as dark
    as it); without a clear crossing, or with too faint a cable, it is kept.
    """
    arc = arc_length(path)
    reach = 3.0 * half_width + 3.0
    stretch = (arc >= arc[-1] - reach - 20.0) & (arc < arc[-1] - reach)
    if arc[-1] < 2.0 * reach + 20.0 or stretch.sum() < 10:
        return path
    fit = path[arc >= arc[-1] - reach]
    direction = fit[-1] - fit[0]
    norm = np.linalg.norm(direction)
    if norm < 1.0:
        return path
    direction /= norm
    to_cable = _to_cable(image, table, path[stretch])
    if to_cable is None:
        return path
    steps = np.arange(-reach, reach, 0.25)
    line = path[-1] + steps[:, None] * direction
    share = _cable_share(image, table, line, to_cable)
    if _median(share[steps < -reach + half_width]) < 0.5:
        return path  # Not on the cable where the search starts.
    below = np.flatnonzero(share < 0.5)
    if below.size == 0 or below[0] == 0:
        return path
    k = int(below[0])
    s0, s1 = share[k - 1], share[k]
    visible_end = steps[k - 1] + (s0 - 0.5) / (s0 - s1) * (steps[k] - steps[k - 1])
    # The cable's width from the same shares across it (the cable-dark image is smoothed).
    across = 2.0 * half_width + 3.0
    dark = _share_darkness(image, table, to_cable, path[stretch], across)
    left, right, has_left, has_right, _ = cable_edges(path[stretch], across, dark)
    both = has_left & has_right
    if both.sum() < 5:
        return path
    end = visible_end - inset_widths * float(_median((right - left)[both]))
    if end >= 0.0:
        return path
    kept = path[arc < arc[-1] + end]
    return np.vstack([kept, path[-1] + end * direction])


def _share_darkness(image, table, to_cable, points, reach: float) -> np.ndarray:
    """float32: 100 (1 - the cable's share of the colour, `place_far_end`'s), the cable dark,
    computed only in the box of the pixels that profiles of `reach` px across the `points`
    read (2 px more each side, for the bilinear neighbours), 0 elsewhere; from the frame's
    origin to the box's far corner (the frame's pixel coordinates, and its border where the
    box meets it)."""
    height, width = image.shape[:2]
    (u0, v0), (u1, v1) = points.min(axis=0), points.max(axis=0)
    margin = reach + 2.0
    box = (
        slice(max(int(math.floor(v0 - margin)), 0), min(int(math.ceil(v1 + margin)) + 1, height)),
        slice(max(int(math.floor(u0 - margin)), 0), min(int(math.ceil(u1 + margin)) + 1, width)),
    )
    shares = cv2.transform(
        cv2.subtract(image[box].astype(np.float32), table[box].astype(np.float32)),
        (to_cable / (to_cable @ to_cable))[None, :].astype(np.float32),
    )
    dark = np.zeros((box[0].stop, box[1].stop), np.float32)
    dark[box] = 100.0 * (1.0 - shares)
    return dark


def _to_cable(image, table, points) -> np.ndarray | None:
    """(3,) the cable's median colour less the `table` estimate's (BGR) at the `points`, or
    None where under 20 grey levels apart (too faint a cable to measure a share of)."""
    to_cable = _median(colours_at(image, points)) - _median(colours_at(table, points))
    return None if to_cable @ to_cable < 20.0**2 else to_cable


def _cable_share(image, table, points, to_cable) -> np.ndarray:
    """(K,) the cable's share of the colour at the `points`: the colour less the `table`
    estimate's, projected on `to_cable` (`_to_cable`), 1 on the cable and 0 on the table."""
    difference = colours_at(image, points) - colours_at(table, points)
    return difference @ to_cable / (to_cable @ to_cable)


def _start_fit_skip(half_width: float, config: VfpConfig) -> float:
    """How much of the path's start the start fit skips, px: `start_fit_skip_px`, and at least
    a width (a wide cable cut by the marker thins into a fork as long as its half width)."""
    return max(config.start_fit_skip_px, 2.0 * half_width)


def _onto_cable_at_start(path, image, table, half_width: float, config: VfpConfig) -> np.ndarray:
    """The path from where it last leaves the cable near the marker: where a point within
    the start fit's reach (`_attach_start`'s skip and length) past the skip has under half
    the cable's share of the colour (the colour less the `table` estimate's, projected on the
    cable's median colour less the table's over the 30 px after that reach), the points up to
    it are dropped. A shadow or an object by the tool that segments with the cable widens its
    mask there and draws the skeleton off the cable, and the start fit off its line."""
    arc = arc_length(path)
    skip = _start_fit_skip(half_width, config)
    reach = skip + config.start_fit_length_px
    stretch = (arc >= reach) & (arc < reach + 30.0)
    if stretch.sum() < 10:
        return path
    to_cable = _to_cable(image, table, path[stretch])
    if to_cable is None:
        return path
    off = np.flatnonzero(_cable_share(image, table, path[arc < reach], to_cable) < 0.5)
    if off.size == 0 or arc[off[-1]] < skip:
        return path  # Off the cable only where the start fit skips the path anyway.
    return path[int(off[-1]) + 1 :]


def _attach_start(
    path: np.ndarray, marker: Marker, image, half_width: float, config: VfpConfig
) -> np.ndarray:
    """Replace the path's first `start_fit_skip_px` by its continuation to the cable's end at
    the marker.

    A line (or with `start_fit_quadratic` a parabola, in the frame of the chord) is fitted to
    the next `start_fit_length_px` of the path and followed back into the marker, to where the
    cable's share of the colour along it falls to half its share on the cable (`cable_end`).
    Without a clear crossing the end is half a pixel outside the marker contour (which runs
    through its boundary pixels' centres); if the continuation misses the marker, the path is
    kept.
    """
    arc = arc_length(path)
    skip = _start_fit_skip(half_width, config)
    length = config.start_fit_length_px
    window = (arc >= skip) & (arc <= skip + length)
    if window.sum() < 5:
        return path
    fit = path[window]
    centre = fit.mean(axis=0)
    _, _, vt = np.linalg.svd(fit - centre)
    direction = vt[0] if vt[0] @ (fit[-1] - fit[0]) > 0 else -vt[0]
    normal = np.array([-direction[1], direction[0]])
    along, across = (fit - centre) @ direction, (fit - centre) @ normal
    coefficients = np.polyfit(along, across, 2 if config.start_fit_quadratic else 1)

    def continuation(t):
        """The fitted curve at `t` px back from the window's centre (t > 0 towards the marker)."""
        t = np.asarray(t, float)
        return centre - t[..., None] * direction + np.polyval(coefficients, -t)[..., None] * normal

    # Where the straight continuation meets the marker contour's edges a -> b.
    back = -direction
    a = marker.contour
    edge = np.concatenate([a[1:], a[:1]]) - a  # np.roll's, cheaper.
    offset = a - centre
    denominator = back[0] * edge[:, 1] - back[1] * edge[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (offset[:, 0] * edge[:, 1] - offset[:, 1] * edge[:, 0]) / denominator
        s = (offset[:, 0] * back[1] - offset[:, 1] * back[0]) / denominator
    hit = (np.abs(denominator) > 1e-12) & (t > 0) & (s >= 0) & (s <= 1)
    if not hit.any():
        return path
    t_contour = float(t[hit].min())
    # The table beside the fitted stretch, clear of the cable's blurred edges and the marker.
    beside = np.vstack([fit + side * (2.0 * half_width + 3.0) * normal for side in (-1.0, 1.0)])
    table = colours_at(image, beside)[~in_mask(marker.mask, beside)]
    t_exit = None
    if len(table):
        # Through the whole marker: a cable lying on it ends inside it.
        t_far = float(t[hit].max()) + 1.0
        t_exit = cable_end(image, continuation, t_far, marker.bgr, _median(table))
    if t_exit is None:
        t_exit = t_contour - 0.5
    if t_exit <= 0 or t_exit > skip + length + config.max_start_distance_px:
        return path
    rest = path[arc >= skip]
    t_rest = -float((rest[0] - centre) @ direction)
    lead = np.linspace(t_exit, t_rest, max(int(t_exit - t_rest), 1) + 1)[:-1]
    return np.vstack([continuation(lead), rest])


def cable_end(image, curve, t_max, marker_bgr, table_bgr) -> float | None:
    """The t in [0, t_max] px where the cable's share of the colour along `curve(t)` first falls
    to half its share at t <= 4 px (on the cable), or None.

    Each colour is unmixed into the cable's, the marker's and the table's (least squares, the
    shares summing to 1), the cable's being the median colour at t <= 4 px. A blur mixes the
    three linearly, so the half-share crossing stays at the cable's end, also where a blur
    wider than the cable lets the marker's colour show through a cable lying on it.
    """
    steps = np.arange(0.0, t_max, 0.25)
    colours = colours_at(image, curve(steps))
    table = np.asarray(table_bgr, float)
    cable = _median(colours[steps <= 4.0])
    to_cable, to_marker = cable - table, np.asarray(marker_bgr, float) - table
    # The marker must stand out from every mix of cable and table (20 grey levels off the line).
    off_line = to_marker - (to_marker @ to_cable) / max(to_cable @ to_cable, 1e-9) * to_cable
    if off_line @ off_line < 20.0**2 or to_cable @ to_cable < 20.0**2:
        return None
    shares, *_ = np.linalg.lstsq(np.column_stack([to_cable, to_marker]), (colours - table).T)
    share = np.convolve(shares[0], np.ones(3) / 3, mode="same")
    below = np.flatnonzero(share[1:-1] <= 0.5) + 1
    if below.size == 0:
        return None
    k = int(below[0])
    f0, f1 = share[k - 1], share[k]
    return float(steps[k - 1] + (f0 - 0.5) / (f0 - f1) * (steps[k] - steps[k - 1]))
