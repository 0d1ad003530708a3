"""Potential energy of the mass-spring DLO, with its analytic gradient and banded Hessian.

The energy of an ``(N, 2)`` shape ``c`` (m) is, in J (docs/method.md, Plant),

    E = E_s + E_b,
    E_s = sum_{n=2..N}   ks/2 (||c_n - c_{n-1}|| - l_s)^2,
    E_b = sum_{n=2..N-1} kb/2 gamma_n^2,
    gamma_n = atan2(cross(u, w), dot(u, w)),  u = c_n - c_{n-1},  w = c_{n+1} - c_n.

It is a sum of terms over single segments and pairs of adjacent segments, so in the flattened
coordinates ``[x1, y1, x2, y2, ...]`` its Hessian is banded with half-bandwidth
`HALF_BANDWIDTH`; `MassSpringEnergy.hessian_of` assembles it, vectorized over the segments, in
LAPACK's upper banded storage ``ab[5 + i - j, j] = H[i, j]`` (`dense_hessian` expands it).
`dlo_drake.plants.mass_spring.MassSpringModel` minimizes the energy with these derivatives.
"""

from typing import NamedTuple

import numpy as np

from dlo_drake.dlo import DloParams

# Half-bandwidth of the Hessian in the flattened coordinates: a bending term couples the
# coordinates of three consecutive points (6 coordinates).
HALF_BANDWIDTH = 5


class SegmentTerms(NamedTuple):
    """Per-segment quantities of a shape (segment i from c_i to c_{i+1}, 0-based)."""

    ex: np.ndarray  # (N-1,) segment x components, m
    ey: np.ndarray  # (N-1,) segment y components, m
    l2: np.ndarray  # (N-1,) squared lengths, m^2
    length: np.ndarray  # (N-1,) lengths, m
    gamma: np.ndarray  # (N-2,) turning angles at c_2 .. c_{N-1}, rad
    dgamma: np.ndarray  # (N-1,) gamma_{i-1} - gamma_i (zero-padded), rad


def _assembly_indices(n: int):
    """Scatter pattern of the Hessian's segment blocks into upper banded storage.

    The Hessian is assembled from the segment blocks ``A_i = d2E/de_i^2`` (i = 0 .. N-2) and
    ``B_i = d2E/de_i de_{i+1}`` (i = 0 .. N-3), ``e_i = c_{i+1} - c_i``; by the chain rule the
    point blocks are ``H[p, p] = A_{p-1} + A_p - B_{p-1} - B_{p-1}^T``,
    ``H[p, p+1] = B_{p-1} + B_p - A_p`` and ``H[p, p+2] = -B_p`` (out-of-range blocks are zero),
    stored as ``ab[5 + i - j, j] = H[i, j]``, i <= j. The values are concatenated as
    ``[Axx, Ayy, Axy, Bxx, Bxy, Byx, Byy]``.

    Returns:
        ``(dst, src, sign)``: ``ab.flat[dst] += sign * values[src]``.
    """
    na, nb = n - 1, n - 2
    a_xx, a_yy, a_xy = 0, na, 2 * na
    b_xx, b_xy, b_yx, b_yy = (3 * na + k * nb for k in range(4))
    width = 2 * n
    dst, src, sign = [], [], []

    def add(row, col, value, s):  # H entry at banded (row, col) += s * values[value]
        dst.append(row * width + col)
        src.append(value)
        sign.append(s)

    u = HALF_BANDWIDTH
    for i in range(na):  # A_i enters H[i, i] and H[i+1, i+1] (+), H[i, i+1] (-).
        for p in (i, i + 1):
            add(u, 2 * p, a_xx + i, 1.0)
            add(u, 2 * p + 1, a_yy + i, 1.0)
            add(u - 1, 2 * p + 1, a_xy + i, 1.0)
        add(u - 2, 2 * i + 2, a_xx + i, -1.0)  # H[2i, 2i+2]
        add(u - 1, 2 * i + 2, a_xy + i, -1.0)  # H[2i+1, 2i+2]
        add(u - 3, 2 * i + 3, a_xy + i, -1.0)  # H[2i, 2i+3]
        add(u - 2, 2 * i + 3, a_yy + i, -1.0)  # H[2i+1, 2i+3]
    for i in range(nb):  # B_i enters H[i+1, i+1], H[i, i+1], H[i+1, i+2] and H[i, i+2].
        p = i + 1
        add(u, 2 * p, b_xx + i, -2.0)
        add(u, 2 * p + 1, b_yy + i, -2.0)
        add(u - 1, 2 * p + 1, b_xy + i, -1.0)
        add(u - 1, 2 * p + 1, b_yx + i, -1.0)
        for q in (i, i + 1):  # H[q, q+1] += B_i
            add(u - 2, 2 * q + 2, b_xx + i, 1.0)
            add(u - 1, 2 * q + 2, b_yx + i, 1.0)
            add(u - 3, 2 * q + 3, b_xy + i, 1.0)
            add(u - 2, 2 * q + 3, b_yy + i, 1.0)
        add(u - 4, 2 * i + 4, b_xx + i, -1.0)  # H[2i, 2i+4]
        add(u - 3, 2 * i + 4, b_yx + i, -1.0)  # H[2i+1, 2i+4]
        add(u - 5, 2 * i + 5, b_xy + i, -1.0)  # H[2i, 2i+5]
        add(u - 4, 2 * i + 5, b_yy + i, -1.0)  # H[2i+1, 2i+5]
    return np.array(dst), np.array(src), np.array(sign)


def dense_hessian(ab: np.ndarray) -> np.ndarray:
    """The dense symmetric ``(2N, 2N)`` matrix of a Hessian in upper banded storage, N/m."""
    size = ab.shape[1]
    dense = np.zeros((size, size))
    for offset in range(HALF_BANDWIDTH + 1):
        idx = np.arange(size - offset)
        dense[idx, idx + offset] = ab[HALF_BANDWIDTH - offset, offset:]
        dense[idx + offset, idx] = ab[HALF_BANDWIDTH - offset, offset:]
    return dense


class MassSpringEnergy:
    """The energy ``E_s + E_b`` of an N-point shape and its derivatives (see the module docstring).

    The methods take unchecked ``(N, 2)`` float arrays (m): callers validate user input.

    Args:
        params: the DLO; uses ``num_points`` N, ``segment_length`` l_s (m), ``ks`` (N/m) and
            ``kb`` (N m / rad).
    """

    def __init__(self, params: DloParams):
        n = params.num_points
        self._n = n
        self._ls = params.segment_length
        self._ks = params.ks
        self._kb = params.kb
        # Number of bending terms each segment enters (1 for the end segments, else 2).
        self._bend_count = np.full(n - 1, 2.0)
        self._bend_count[[0, -1]] = 1.0
        self._l2_floor = (1e-9 * self._ls) ** 2
        self._ks_ls = self._ks * self._ls
        self._kb_count = self._kb * self._bend_count
        self._asm_dst, self._asm_src, self._asm_sign = _assembly_indices(n)
        self._asm_size = (HALF_BANDWIDTH + 1) * 2 * n

    def terms(self, c: np.ndarray) -> SegmentTerms:
        """The per-segment quantities the energy and its derivatives are made of."""
        e = c[1:] - c[:-1]
        ex, ey = e[:, 0], e[:, 1]
        # Guard against coincident points (only in absurd guesses; the line search rejects them).
        l2 = np.maximum(ex * ex + ey * ey, self._l2_floor)
        length = np.sqrt(l2)
        gamma = np.arctan2(ex[:-1] * ey[1:] - ey[:-1] * ex[1:], ex[:-1] * ex[1:] + ey[:-1] * ey[1:])
        # gamma_{i-1} - gamma_i for segment i, with gamma_{-1} = gamma_{N-1} = 0.
        padded = np.zeros(self._n)
        padded[1:-1] = gamma
        return SegmentTerms(ex, ey, l2, length, gamma, padded[:-1] - padded[1:])

    def energy_of(self, terms: SegmentTerms) -> float:
        """``E_s + E_b``, J, from a shape's `SegmentTerms`."""
        stretch = terms.length - self._ls
        gamma = terms.gamma
        return 0.5 * (self._ks * float(stretch @ stretch) + self._kb * float(gamma @ gamma))

    def energy(self, c: np.ndarray) -> float:
        """``E_s + E_b`` of the shape ``c``, J."""
        return self.energy_of(self.terms(c))

    def gradient_of(self, terms: SegmentTerms) -> np.ndarray:
        """``(N, 2)`` gradient, N."""
        ex, ey, l2, length = terms.ex, terms.ey, terms.l2, terms.length
        # dE/de_i = ks (1 - l_s/l_i) e_i + kb (gamma_{i-1} - gamma_i) dtheta_i/de_i, with the
        # heading gradient dtheta/de = (-e_y, e_x) / |e|^2.
        coef = self._ks - self._ks_ls / length
        bend = self._kb * terms.dgamma / l2
        # Chain rule with e_i = c_{i+1} - c_i: dE/dc_p = dE/de_{p-1} - dE/de_p.
        padded = np.zeros((self._n + 1, 2))
        padded[1:-1, 0] = coef * ex - bend * ey
        padded[1:-1, 1] = coef * ey + bend * ex
        return padded[:-1] - padded[1:]

    def hessian_of(self, terms: SegmentTerms, convex: bool = False) -> np.ndarray:
        """Upper banded storage ``ab[5 + i - j, j] = H[i, j]`` of the ``(2N, 2N)`` Hessian, N/m.

        With ``convex``, of a positive semi-definite approximation instead: the negative
        transverse stiffness of compressed springs is dropped, and so is the bending term
        ``gamma Hess(gamma)`` (a Gauss-Newton approximation of the bending energy).
        """
        ex, ey, l2, length = terms.ex, terms.ey, terms.l2, terms.length
        ks, kb = self._ks, self._kb
        # Segment blocks A_i = d2E/de_i^2 (i = 0 .. N-2), with P = e e^T / l^2:
        # stretch ks[(1 - l_s/l)(I - P) + P]; bending kb count_i t t^T = kb count_i (I - P) / l^2
        # (t = dtheta/de = (-e_y, e_x) / l^2, count_i the number of angles segment i enters)
        # plus kb (gamma_{i-1} - gamma_i) Htheta, Htheta = [[2 Pxy, Pyy - Pxx], [., -2 Pxy]] / l^2.
        inv = 1.0 / l2
        pxx = ex * ex * inv
        pyy = ey * ey * inv
        pxy = ex * ey * inv
        transverse = ks - self._ks_ls / length
        if convex:
            transverse = np.maximum(transverse, 0.0)
        alpha = transverse + self._kb_count * inv  # the coefficient of I - P
        along = ks - alpha
        if convex:
            axx = alpha + along * pxx
            ayy = alpha + along * pyy
            axy = along * pxy
        else:
            b = kb * terms.dgamma * inv
            b2pxy = 2.0 * b * pxy
            axx = alpha + along * pxx + b2pxy
            ayy = alpha + along * pyy - b2pxy
            axy = along * pxy + b * (pyy - pxx)
        # Adjacent-segment blocks B_i = d2E/de_i de_{i+1} = -kb t_i t_{i+1}^T (i = 0 .. N-3).
        tx = ey * inv  # -t_x
        ty = ex * inv
        ktx = kb * tx[:-1]  # -kb t_x of segment i
        kty = -kb * ty[:-1]  # -kb t_y of segment i
        values = np.concatenate(
            (axx, ayy, axy, ktx * -tx[1:], ktx * ty[1:], kty * -tx[1:], kty * ty[1:])
        )
        # Point blocks by the chain rule (see `_assembly_indices`), scattered into banded storage.
        flat = np.bincount(
            self._asm_dst, weights=values[self._asm_src] * self._asm_sign, minlength=self._asm_size
        )
        return flat.reshape(HALF_BANDWIDTH + 1, 2 * self._n)
