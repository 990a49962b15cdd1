"""Closed-form placement of one detour (the trapezoid W0..W3) in a leg frame, for the corrected G2CBS
avoidance strategy (method ``g2cbs``; derivation in docs/g2cbs-corrected.md).

``design_candidates`` ranks every (theta1, theta2) pair of the chain table (and the variants with W0 / W3 on
the leg's waypoints) by the estimated length change and places the best ones on demand. Frame: the leg's,
normalised so that the detour goes towards +y; metres, radians.

Closed form (one "side" = W0/W1, the W2/W3 side is the same problem mirrored, x -> -x): every edge e of the
inner boundary (the climb line and the chords of the W1 chain, ``chains.ChainTable``) must keep each circle
R below its line, which with W1 = (x1, h) reads x1 <= cot(beta_e) h + icpt_e; W0 = W1 - h (cot theta, 1) must
stay right of ``base`` (the window start plus W0's own d), x1 >= base + h cot(theta). Both hold for
h >= hmin(theta). Then h = max(hmin(theta1), hmin'(theta2), top of the circles), and the pair is feasible
when W0..W3 fit the window with W1W2 holding its two corners. The estimate is h (tan(theta1/2) +
tan(theta2/2)) minus what the corners save over their polyline.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from . import design_kernel
from .chains import ChainTable, TableView, save
from .equations import constants, min_corner_d

__all__ = ["DESIGN_MARGIN", "MAX_CANDIDATES", "CandidateList", "Design", "Merge", "design_candidates"]

#: design margin (m) added to every safety radius when placing waypoints
DESIGN_MARGIN = 1e-7
#: how many (theta1, theta2, variant) candidates are certified before a group is declared unfit
MAX_CANDIDATES = 6


class Design(NamedTuple):
    """One placed detour in a leg frame (normalised: the detour towards +y): climb and descent angles
    (rad), height h (m), the x of W0..W3 (m), whether W0 is the leg's first waypoint / W3 its last, and
    the estimated length change (m)."""

    theta1: float
    theta2: float
    h: float
    x: tuple[float, float, float, float]
    merged: tuple[bool, bool]
    estimate: float


class Merge(NamedTuple):
    """Facts about the neighbouring leg when W0 (W3) may coincide with the leg's end waypoint (the paper's
    "remove W3", step o): its direction ``phi`` (rad) in the normalised frame, seen from the merged waypoint
    as the left side sees its incoming leg; its ``length`` (m); the d (m) of its far corner; the old d (m)
    and saving (m per m of d) of the merged waypoint."""

    phi: float
    length: float
    d_far: float
    d_old: float
    s_old: float


class _Circles(NamedTuple):
    """Circles in the normalised leg frame as lists: centre x, y and design radius R + margin (m), and the
    height (m) of the highest top (at least 1e-9)."""

    x: list[float]
    y: list[float]
    R: list[float]
    top: float


class _Rows(NamedTuple):
    """The design's variants (rows): [W0/W1 side, its merged variant?, W2/W3 side (mirrored), its merged
    variant?], so that the left and the right variants are contiguous blocks (``nl`` left rows of ``V``).
    Per row and angle: ``base`` (W0 must stay right of it: x1 >= base + h cot theta), ``hneed`` (least h from
    the climb-leg length: need * sin(theta)) and ``extra`` (the length estimate's change from the side's end
    corner: W0's saving, or the merged waypoint's change)."""

    nl: int
    V: int
    mirrored: list[bool]
    pinned: list[bool]
    base: np.ndarray
    hneed: np.ndarray
    extra: np.ndarray


def _circles(circles) -> _Circles:
    rows = circles.tolist() if isinstance(circles, np.ndarray) else circles
    if len(rows) == 1:  # the common case, without the comprehensions (the same floats)
        c = rows[0]
        y, R = float(c[1]), float(c[2]) + DESIGN_MARGIN
        return _Circles([float(c[0])], [y], [R], max(y + R, 1e-9))
    x = [float(c[0]) for c in rows]
    y = [float(c[1]) for c in rows]
    R = [float(c[2]) + DESIGN_MARGIN for c in rows]
    return _Circles(x, y, R, max(max(a + r for a, r in zip(y, R, strict=True)), 1e-9))


def _merged_row(v: TableView, mg: Merge, kappa: float, c2: str, hneed: np.ndarray) -> np.ndarray:
    """The length-estimate change of a merged variant per angle (inf where the merged waypoint's corner
    does not fit its other leg, or is a U-turn); fills the row's least h (``hneed``) in place."""
    th = v.tab.theta
    gam = np.abs((th - mg.phi + math.pi) % (2.0 * math.pi) - math.pi)
    dA = min_corner_d(np.minimum(gam, math.pi - 1e-6), kappa, constants(c2)[3])  # at the merged waypoint
    ok = (gam < math.pi - 1e-6) & (dA <= mg.length * (1.0 - 1e-9) - mg.d_far)
    ex = (mg.d_old * mg.s_old) - dA * save(gam, c2) - v.ds
    ex[~ok] = np.inf
    np.multiply(dA + v.d, v.tab.sin, out=hneed)
    return ex


def _rows(v: TableView, kappa: float, c2: str, xlo: float, xhi: float, L: float, left: Merge | None,
          right: Merge | None) -> _Rows:
    nl = 2 if left is not None else 1
    V = nl + (2 if right is not None else 1)
    N = len(v.d)
    base, hneed, extra = np.empty((V, N)), np.empty((V, N)), np.empty((V, N))
    np.add(xlo, v.d, out=base[0])  # W0/W1 side: xlo + d
    np.subtract(v.d, xhi, out=base[nl])  # W2/W3 side (mirrored): d - xhi
    hneed[0] = hneed[nl] = v.need_sin
    extra[0] = extra[nl] = v.mds2
    if left is not None:
        base[1] = 0.0
        extra[1] = _merged_row(v, left, kappa, c2, hneed[1])
    if right is not None:
        base[nl + 1] = -L
        extra[nl + 1] = _merged_row(v, right, kappa, c2, hneed[nl + 1])
    return _Rows(nl, V, [False] * nl + [True] * (V - nl), [False, True][:nl] + [False, True][:V - nl], base,
                 hneed, extra)


class _Heights(NamedTuple):
    """Per row and angle the least height hmin (m; inf where the climb line cuts a circle), and the bounds on
    W1's x at one angle t: ``x1_bounds(t)`` -> (climb-line term P, chord slopes cot(beta), chord intercepts
    Q), for one circle unwrapped (``one``) or per circle."""

    hmin: np.ndarray
    x1_bounds: Callable
    one: bool


def _heights_one(v: TableView, rows: _Rows, c: _Circles) -> _Heights:
    """``_heights`` for one circle and a table whose chords are all flatter than their climb lines: the edge
    axis first and no circle axis (the same float operations as the general form)."""
    tab, nl = v.tab, rows.nl
    x0c, y0c, r0 = c.x[0], c.y[0], c.R[0]
    QT = (v.doffT - r0) * v.isbT - v.cbT * y0c  # (ne, N)
    u = rows.base.copy()  # = base - sgn xc: sgn = +1 on the left rows, -1 on the mirrored ones (exact)
    u[:nl] -= x0c
    u[nl:] += x0c
    hreq = u[None, :, :] - QT[:, None, :]
    hreq *= v.idT[:, None, :]  # (ne, V, N)
    hmin = np.maximum.reduce(hreq, axis=0)  # = hreq.max(axis=0), without its Python wrapper
    np.maximum(hmin, rows.hneed, out=hmin)
    P = v.neg_cot * y0c - r0 / tab.sin  # = -cot(theta) yc - R / sin(theta)  (N,)
    if -r0 < y0c < 0.0:
        w = math.sqrt(max(r0 * r0 - y0c * y0c, 0.0))
        np.maximum(P, -w, out=P, where=tab.cos * w + tab.sin * y0c <= 0.0)
    hmin[u > P + 1e-12] = np.inf  # the climb line cuts the circle
    return _Heights(hmin, _one_bounds(v, QT, P), True)


def _one_bounds(v: TableView, QT: np.ndarray, P: np.ndarray) -> Callable:
    """``_Heights.x1_bounds`` of one circle from its chord intercepts QT (ne, N) and climb-line bound P (N,)."""

    def x1_bounds(t):  # the climb line's and the chords' (cot beta, intercept) at angle t
        return P[t].item(), v.cbT[:, t].tolist(), QT[:, t].tolist()

    return x1_bounds


def _heights(v: TableView, rows: _Rows, c: _Circles) -> _Heights:
    """The least height per row and angle: chords of the W1 chain ask x1 <= cot(beta) h + sgn xc + Q, W0 in
    the window asks x1 >= base + h cot(theta), so h >= (base - sgn xc - Q) / (cot(beta) - cot(theta)) for
    every chord and circle; the climb line through W0 and W1 asks base <= sgn xc + P over its full line,
    or, when the circle reaches below the leg and the climb is steeper than the circle's tangent at Pc1,
    only base <= sgn xc - w for the segment from W0 = Pc1 upwards."""
    tab = v.tab
    if len(c.x) == 1 and tab.all_pos:
        return _heights_one(v, rows, c)
    d = v.d
    xc, yc, R = np.array(c.x), np.array(c.y), np.array(c.R)
    sgn = np.array([-1.0 if mir else 1.0 for mir in rows.mirrored])
    Q = (d[:, None, None] * tab.off[:, :, None] - R[None, None, :]) * tab.inv_sin_beta[:, :, None] \
        - tab.cot_beta[:, :, None] * yc[None, None, :]  # (N, ne, nc)
    u = rows.base[:, :, None] - sgn[:, None, None] * xc[None, None, :]  # (V, N, nc)
    num = u[:, :, None, :] - Q[None]
    if tab.all_pos:
        hreq = num * tab.inv_den[None, :, :, None]
    else:  # a chord parallel to the climb line: it asks num <= 0 whatever h
        hreq = np.where(tab.pos_den[None, :, :, None], num * tab.inv_den[None, :, :, None],
                        np.where(num <= 1e-12, -np.inf, np.inf))
    hmin = np.maximum(hreq.reshape(rows.V, len(d), -1).max(axis=2), rows.hneed)
    P = -tab.cot[:, None] * yc[None, :] - R[None, :] / tab.sin[:, None]  # (N, nc)
    if any(-r < y < 0.0 for y, r in zip(c.y, c.R, strict=True)):
        w = np.sqrt(np.maximum(R * R - yc * yc, 0.0))
        valid = (yc < 0.0)[None, :] & (np.abs(yc) < R)[None, :] & (tab.cos[:, None] * w + tab.sin[:, None] * yc
                                                                    <= 0.0)
        P = np.where(valid, np.maximum(P, -w[None, :]), P)
    hmin[(u > P[None] + 1e-12).any(axis=2)] = np.inf

    def x1_bounds(t):
        return P[t].tolist(), tab.cot_beta[t].tolist(), Q[t].tolist()

    return _Heights(hmin, x1_bounds, False)


def _ranking(v: TableView, rows: _Rows, hmin: np.ndarray, h_top: float) -> np.ndarray:
    """The estimate of every (left row, right row, theta1, theta2), flattened (nl, nr, N, N), in float32 (it
    only ranks the pairs: the chosen pair's h and W positions are recomputed in float64); inf where
    W0..W3 do not fit the window."""
    tab, nl = v.tab, rows.nl
    f32 = np.float32
    h32 = hmin.astype(f32)
    np.maximum(h32, f32(h_top), out=h32)  # max(max(a, b), t) == max(max(a, t), max(b, t))
    H = np.maximum(h32[:nl, None, :, None], h32[None, nl:, None, :])  # (nl, nr, N, N)
    b32 = (rows.base + v.d).astype(f32)
    e32 = rows.extra.astype(f32)
    J = H * tab.ht_sum32
    J += e32[:nl, None, :, None]
    J += e32[None, nl:, None, :]
    H *= tab.cot_sum32
    H += b32[:nl, None, :, None]
    H += b32[None, nl:, None, :]  # now (base_l + d) + (base'_r + d) + h (cot1 + cot2): must be <= 0
    J[H > 0.0] = np.inf
    return J.ravel()


class _Placer:
    """Places a ranked (left row, right row, theta1, theta2) key in float64: h, then W1 and W2 as close to
    the circles as the chains allow, W0 and W3 from the climb and descent angles."""

    def __init__(self, v: TableView, rows: _Rows, heights: _Heights, circles: _Circles, L: float):
        self.v, self.rows, self.heights, self.circles, self.L = v, rows, heights, circles, L

    def _lim_x1(self, row: int, t: int, h: float) -> float:
        """The least upper bound on W1's x (m) from the climb line and the chords, at angle t."""
        sv = -1.0 if self.rows.mirrored[row] else 1.0
        Pt, cb, Qt = self.heights.x1_bounds(t)
        cot, xcl = self.v.cot, self.circles.x
        if self.heights.one:  # the one circle's values unwrapped (same sums as the general form)
            sx = sv * xcl[0]
            return min(sx + Pt + h * cot[t], min(c * h + sx + q for c, q in zip(cb, Qt, strict=True)))
        return min(min(sv * x + p for x, p in zip(xcl, Pt, strict=True)) + h * cot[t],
                   min(c * h + sv * x + q[m] for c, q in zip(cb, Qt, strict=True) for m, x in enumerate(xcl)))

    def place(self, key: int, estimate: float) -> Design:
        rows, v, N = self.rows, self.v, len(self.v.d)
        r, j = divmod(key, N)  # = np.unravel_index(key, (nl, nr, N, N))
        r, i = divmod(r, N)
        a_, b_ = divmod(r, rows.V - rows.nl)
        vl, vr = a_, rows.nl + b_
        hmin, cot, dl = self.heights.hmin, v.cot, v.d_list
        h = max(float(hmin[vl, i]), float(hmin[vr, j]), self.circles.top)
        pin_l, pin_r = rows.pinned[vl], rows.pinned[vr]
        a1 = float(rows.base[vl, i]) + h * cot[i]
        b1 = self._lim_x1(vl, i, h)
        b2 = -(float(rows.base[vr, j]) + h * cot[j])
        a2 = -self._lim_x1(vr, j, h)
        wneed = dl[i] + dl[j]
        if pin_l and pin_r:
            x1, x2 = a1, b2
        elif pin_l:
            x1 = a1
            x2 = min(max(a2, x1 + wneed), b2)
        elif pin_r:
            x2 = b2
            x1 = max(min(b1, x2 - wneed), a1)
        else:  # W1 and W2 as close to the circles as the chains allow; widen the top if W1W2 is short
            x1, x2 = b1, max(a2, b1 + wneed)
            if x2 > b2:
                x2 = b2
                x1 = max(min(b1, x2 - wneed), a1)
        x0 = 0.0 if pin_l else x1 - h * cot[i]
        x3 = self.L if pin_r else x2 + h * cot[j]
        return Design(v.theta[i], v.theta[j], h, (float(x0), float(x1), float(x2), float(x3)), (pin_l, pin_r),
                      estimate)


def design_candidates(tab: ChainTable, kappa: float, c2: str, circles, xlo: float, xhi: float, L: float,
                      left_merge: Merge | None, right_merge: Merge | None) -> CandidateList:
    """Candidate detours, best estimate first, for circles (nc, 3) = (xc, yc, R) in the normalised leg frame
    (detour towards +y), within the window [xlo, xhi] (m) that the detour's spirals may use, on a leg of
    length L (m), at kappa (1/m). ``left_merge`` / ``right_merge``: None, or the ``Merge`` facts when W0 /
    W3 may coincide with the leg's end waypoint. The closed form is the module docstring's."""
    c = _circles(circles)
    # a climb or descent shallower than atan(h_top / leg length) cannot fit: drop those angles (pruning only)
    i0 = max(bisect_left(tab.theta_list, math.atan2(c.top, max(L, 1e-9))) - 1, 0)  # = np.searchsorted
    v = tab.at(kappa, i0)
    rows = _rows(v, kappa, c2, xlo, xhi, L, left_merge, right_merge)
    if len(c.x) == 1 and v.tab.all_pos and design_kernel.enabled():
        # the compiled form of _heights_one and _ranking (the same arrays, bit for bit: design_kernel)
        hmin, QT, P, flat = design_kernel.heights_and_ranking(v, rows, c)
        heights = _Heights(hmin, _one_bounds(v, QT, P), True)
        return CandidateList(flat, _Placer(v, rows, heights, c, L).place)
    heights = _heights(v, rows, c)
    return CandidateList(_ranking(v, rows, heights.hmin, c.top), _Placer(v, rows, heights, c, L).place)


class CandidateList:
    """Up to MAX_CANDIDATES designs, best estimate first, each found and placed on first access; an
    item is None once the feasible pairs are exhausted. ``flat``: the ranking (consumed: each key found is
    set to inf)."""

    def __init__(self, flat: np.ndarray, place: Callable[[int, float], Design]):
        self._flat, self._place, self._keys, self._done = flat, place, [], {}

    def __len__(self) -> int:
        return MAX_CANDIDATES

    def _next(self) -> tuple[int, float] | None:
        f = int(self._flat.argmin())  # (the method: np.argmin's dispatch costs more than the search)
        v = float(self._flat[f])
        if not math.isfinite(v):
            return None
        self._flat[f] = np.inf
        return f, v

    def __getitem__(self, k: int) -> Design | None:
        while len(self._keys) <= k:
            key = self._next() if (not self._keys or self._keys[-1] is not None) else None
            self._keys.append(key)
        if self._keys[k] is None:
            return None
        if k not in self._done:
            self._done[k] = self._place(*self._keys[k])
        return self._done[k]
