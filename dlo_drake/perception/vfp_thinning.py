"""The VFP's thinning: `cv2.ximgproc.thinning`'s Guo-Hall and Zhang-Suen, pixel for pixel, on
the mask's border pixels only.

OpenCV sweeps every pixel of its input twice per iteration (two sub-iterations, each removing
at once the pixels its rule marks from the image as it was before it) until an iteration
removes nothing. Each rule reads only a pixel's 8 neighbours, so it is a table of the 256
neighbourhoods; and it removes only pixels with a background 4-neighbour (asserted on the
tables), so only those are examined: the mask's border, grown by the 4-neighbours of what
each sub-iteration removes. On a cable a few pixels wide this is a few thousand pixels per
sub-iteration instead of the whole bounding box.

A pixel's neighbourhood code is read from a second image kept up to date as pixels go: each
pixel's row of three (left, right and itself as bits 0, 1 and 2), so that the code is three
reads (the rows above, below and of the pixel) instead of eight.
"""

import cv2
import numpy as np

# Neighbour k of a pixel is bit k of its neighbourhood code, in OpenCV's order p2 ... p9:
# (dv, du) = up, up-right, right, down-right, down, down-left, left, up-left.
_NEIGHBOURS = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))


def _removal_table(thinning_type: int, sub_iteration: int) -> np.ndarray:
    """(256,) bool: whether OpenCV's rule of `thinning_type` removes a set pixel with each
    neighbourhood code in `sub_iteration` (0 or 1)."""
    codes = np.arange(256)
    p2, p3, p4, p5, p6, p7, p8, p9 = ((codes >> k) & 1 for k in range(8))
    if thinning_type == cv2.ximgproc.THINNING_GUOHALL:
        c = (
            ((1 - p2) & (p3 | p4))
            + ((1 - p4) & (p5 | p6))
            + ((1 - p6) & (p7 | p8))
            + ((1 - p8) & (p9 | p2))
        )
        n1 = (p9 | p2) + (p3 | p4) + (p5 | p6) + (p7 | p8)
        n2 = (p2 | p3) + (p4 | p5) + (p6 | p7) + (p8 | p9)
        n = np.minimum(n1, n2)
        m = ((p6 | p7 | (1 - p9)) & p8) if sub_iteration == 0 else ((p2 | p3 | (1 - p5)) & p4)
        removed = (c == 1) & (n >= 2) & (n <= 3) & (m == 0)
    else:
        ring = (p2, p3, p4, p5, p6, p7, p8, p9, p2)
        a = sum((ring[k] == 0) & (ring[k + 1] == 1) for k in range(8))
        b = p2 + p3 + p4 + p5 + p6 + p7 + p8 + p9
        m1 = p2 * p4 * p6 if sub_iteration == 0 else p2 * p4 * p8
        m2 = p4 * p6 * p8 if sub_iteration == 0 else p2 * p6 * p8
        removed = (a == 1) & (b >= 2) & (b <= 6) & (m1 == 0) & (m2 == 0)
    assert not removed[(p2 & p4 & p6 & p8) == 1].any()  # Only border pixels are removed.
    return removed


# A neighbourhood's code as `thinned` reads it from its row bits: bit k of `up + 8 * down + 64 *
# centre` is neighbour _ROWS_CODE[k] (the centre row's own pixel, bit 2, is set and overflows
# out of the uint8 byte when multiplied by 64); _ROWS_ORDER maps such codes to OpenCV's.
_ROWS_CODE = ((-1, -1), (-1, 1), (-1, 0), (1, -1), (1, 1), (1, 0), (0, -1), (0, 1))
_ROWS_ORDER = sum(
    ((np.arange(256) >> _ROWS_CODE.index(neighbour)) & 1) << k
    for k, neighbour in enumerate(_NEIGHBOURS)
)

_TABLES = {
    thinning_type: tuple(_removal_table(thinning_type, sub)[_ROWS_ORDER] for sub in (0, 1))
    for thinning_type in (cv2.ximgproc.THINNING_GUOHALL, cv2.ximgproc.THINNING_ZHANGSUEN)
}


def thinned(mask: np.ndarray, thinning_type: int) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) of the pixels of the boolean `mask` that
    `cv2.ximgproc.thinning(np.pad(mask, 1) * 255, thinningType=thinning_type)` keeps, in
    row-major order (`np.nonzero`'s), in `mask`'s own coordinates."""
    tables = _TABLES[thinning_type]
    padded = cv2.copyMakeBorder(mask.astype(np.uint8), 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=0)
    width = padded.shape[1]
    image = padded.ravel()  # 1 on the mask, 2 on the pixels listed on the border.
    four = np.array([-width, 1, width, -1])
    # The set pixels with a background 4-neighbour: those an erosion by the cross removes (the
    # padding keeps every set pixel's neighbours in the image).
    inner = cv2.erode(padded, cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3)))
    border = np.flatnonzero(padded > inner)
    # Each pixel's row: left + 2 * right + 4 * itself (products, not shifts: numpy's uint8
    # shifts are several times slower).
    row_bits = np.zeros(image.size, np.uint8)
    row_bits[1:-1] = image[:-2] + image[2:] * 2 + image[1:-1] * 4
    image[border] = 2
    slot = np.empty(image.size, np.intp)  # Scratch: one of the repeats of a pixel is kept.
    idle = 0  # Sub-iterations in a row that removed nothing: at 2 the image is thinned.
    while idle < 2:
        for table in tables:
            code = (
                row_bits.take(border - width)
                + row_bits.take(border + width) * 8
                + row_bits.take(border) * 64
            )
            removed = table.take(code)
            gone = border[removed]
            if gone.size == 0:
                idle += 1
                continue
            idle = 0
            image[gone] = 0
            row_bits[gone - 1] -= 2
            row_bits[gone] -= 4
            row_bits[gone + 1] -= 1
            # Their set 4-neighbours not yet on it join the border, each once.
            near = (gone + four[:, None]).ravel()
            near = near[image[near] == 1]
            image[near] = 2
            slot[near] = np.arange(len(near))
            near = near[slot[near] == np.arange(len(near))]
            border = np.concatenate([border[~removed], near])
    # On a bool image: numpy's nonzero is several times slower on uint8.
    rows, cols = np.divmod(np.flatnonzero(image.astype(bool)), width)
    return rows - 1, cols - 1
