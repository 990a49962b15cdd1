"""Closed-form placement of one detour (the trapezoid W0..W3) in a leg frame, for the corrected G2CBS
avoidance strategy (``methods.g2cbs_corrected``, method ``g2cbs``; derivation in docs/g2cbs-corrected.md).

``design_candidates`` ranks every (theta1, theta2) pair of the chain table (and the variants with W0 / W3 on
the leg's waypoints) by the estimated length change and places the best ones on demand. Frame: the leg's,
normalised so that the detour goes towards +y; metres, radians.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .avoidance import spiral_length_ratio
from .g2cbs import _const

__all__ = ["DESIGN_MARGIN", "MAX_CANDIDATES", "CandidateList", "Design", "design_candidates", "save", "save_scalar"]

#: design margin (m) added to every safety radius when placing waypoints
DESIGN_MARGIN = 1e-7
#: how many (theta1, theta2, variant) candidates are certified before a group is declared unfit
MAX_CANDIDATES = 6


# -- corner length table --------------------------------------------------------------------------------------------

@lru_cache(maxsize=4)
def _save_table(c2: str) -> tuple[np.ndarray, np.ndarray]:
    """s(gamma) = 2 - (corner length / d) on a grid of deflections (for the length estimate only)."""
    g = np.deg2rad(np.linspace(0.5, 178.0, 120))
    s = np.array([2.0 - spiral_length_ratio(float(x), c2) for x in g])
    return g, s


def save(gamma, c2: str):
    g, s = _save_table(c2)
    return np.interp(gamma, g, s, left=0.0)


def save_scalar(gamma: float, c2: str) -> float:
    g, sv = _save_table(c2)
    return float(np.interp(gamma, g, sv, left=0.0))


def _dk(gamma, c2: str):
    """Eq. (19) times kappa_max (m * 1/m); inf at gamma >= pi."""
    c4 = _const(c2)[3]
    gamma = np.asarray(gamma, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        ch = np.cos(0.5 * gamma)
        return np.where(ch > 1e-12, c4 * np.tan(0.5 * gamma) / np.where(ch > 1e-12, ch, 1.0), np.inf)


def _wrap(a):
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


# -- the per-group detour design ------------------------------------------------------------------------------

@dataclass
class Design:
    """One placed detour in a leg frame (normalised: the detour towards +y)."""

    theta1: float
    theta2: float
    h: float
    x: tuple[float, float, float, float]  # x0, x1, x2, x3
    merged: tuple[bool, bool]  # W0 is the leg's first waypoint / W3 is its last
    estimate: float  # estimated length change (m)


_KCACHE: dict = {}


def _per_kappa(tab, kappa: float):
    """The kappa-dependent columns of a full chain table, cached per (table, kappa) (they repeat for every
    group and every plan at the same kappa_max): d, d s, -2 d s, 2 d sin theta, and d off transposed to
    (ne, N) (edge axis first, so that the max over the edges is a reduction over the outer axis)."""
    key = (id(tab), kappa)
    hit = _KCACHE.get(key)
    if hit is not None and hit[0] is tab:
        return hit[1]
    d = tab.dk / kappa
    ds = d * tab.save
    val = (d, ds, -2.0 * ds, (2.0 * d) * tab.sin, np.ascontiguousarray((d[:, None] * tab.off).T), d.tolist())
    if len(_KCACHE) > 64:
        _KCACHE.clear()
    _KCACHE[key] = (tab, val)
    return val


def _edge_first(tab):
    """Kappa-free (ne, N) copies of the table's per-edge columns and the theta list, cached on the
    (lru-cached, immutable) table."""
    c = tab.__dict__.get("_edge_first")
    if c is None:
        c = (np.ascontiguousarray(tab.inv_sin_beta.T), np.ascontiguousarray(tab.cot_beta.T),
             np.ascontiguousarray(tab.inv_den.T), tab.theta.tolist(), tab.cot.tolist())
        tab.__dict__["_edge_first"] = c
    return c


def _tail(tab, i0: int):
    """``tab.tail(i0)``, cached on the (lru-cached, immutable) table."""
    cache = tab.__dict__.setdefault("_tails", {})
    t = cache.get(i0)
    if t is None:
        t = cache[i0] = tab.tail(i0)
    return t


_SCACHE: dict = {}


def _slices(tab, kappa: float, i0: int) -> tuple:
    """The table at kappa from angle index i0 on, as design_candidates reads it: (tail table, d, d s,
    -2 d s, 2 d sin theta, d off^T, 1/sin beta^T, cot beta^T, 1/den^T, theta list, cot list, d list,
    -cot theta) (views), cached per (table, kappa, i0): plans at one kappa_max revisit a few i0."""
    key = (id(tab), kappa, i0)
    hit = _SCACHE.get(key)
    if hit is not None and hit[0] is tab:
        return hit[1]
    isbT, cbT, idT, thl, cot = _edge_first(tab)
    d, ds, mds2, need_sin, doffT, dl = _per_kappa(tab, kappa)
    t = tab
    if i0 > 0:
        t = _tail(tab, i0)
        d, ds, mds2, need_sin = d[i0:], ds[i0:], mds2[i0:], need_sin[i0:]
        doffT, isbT, cbT, idT = doffT[:, i0:], isbT[:, i0:], cbT[:, i0:], idT[:, i0:]
        thl, cot, dl = thl[i0:], cot[i0:], dl[i0:]
    val = (t, d, ds, mds2, need_sin, doffT, isbT, cbT, idT, thl, cot, dl, -t.cot)  # -cot: exact negation
    if len(_SCACHE) > 512:
        _SCACHE.clear()
    _SCACHE[key] = (tab, val)
    return val


def design_candidates(tab, kappa: float, c2: str, circles: np.ndarray, xlo: float, xhi: float,
                       L: float, left_merge: dict | None, right_merge: dict | None) -> CandidateList:
    """Candidate detours, best estimate first, for circles (nc, 3) = (xc, yc, R) in the normalised leg frame
    (detour towards +y), within the window [xlo, xhi] (m) that the detour's spirals may use.

    ``left_merge`` / ``right_merge``: None, or facts about the neighbouring leg (its direction ``phi`` in the
    normalised frame, seen from the merged waypoint as the left side sees its incoming leg; its length;
    the d of its far corner; the old d and saving of the merged waypoint) when W0 / W3 may coincide with the
    leg's end waypoint (the paper's "remove W3", step o).

    Closed form (one "side" = W0/W1, the W2/W3 side is the same problem mirrored, x -> -x): every edge e
    of the inner boundary (the climb line and the chords of the W1 chain, table ``tab``) must keep each
    circle R below its line, which with W1 = (x1, h) reads x1 <= cot(beta_e) h + icpt_e; W0 = W1 - h
    (cot theta, 1) must stay right of ``base`` (the window start plus W0's own d), x1 >= base + h cot(theta).
    Both hold for h >= hmin(theta). Then h = max(hmin(theta1), hmin'(theta2), top of the circles), and
    the pair is feasible when W0..W3 fit the window with W1W2 holding its two corners. The estimate is
    h (tan(theta1/2) + tan(theta2/2)) minus what the corners save over their polyline.
    """
    rows_c = circles.tolist() if isinstance(circles, np.ndarray) else circles
    nc = len(rows_c)
    if nc == 1:
        c0 = rows_c[0]
        xcl, ycl, Rl = [float(c0[0])], [float(c0[1])], [float(c0[2]) + DESIGN_MARGIN]
        h_top = max(ycl[0] + Rl[0], 1e-9)
    else:
        xcl = [float(c[0]) for c in rows_c]
        ycl = [float(c[1]) for c in rows_c]
        Rl = [float(c[2]) + DESIGN_MARGIN for c in rows_c]
        h_top = max(max(y + r for y, r in zip(ycl, Rl, strict=True)), 1e-9)
    # a climb or descent shallower than atan(h_top / leg length) cannot fit: drop those angles (pruning only)
    i0 = max(bisect_left(_edge_first(tab)[3], math.atan2(h_top, max(L, 1e-9))) - 1, 0)  # = np.searchsorted
    tab, d, ds, mds2, need_sin, doffT, isbT, cbT, idT, thl, cot, dl, neg_cot = _slices(tab, kappa, i0)
    th = tab.theta
    N = len(th)
    # variants (rows): 0 = W0/W1 side, 1 = W2/W3 side (mirrored), then the merged W0 / W3 variants.
    # base: W0 must stay right of it (x1 >= base + h cot theta); need: least climb-leg length; extra: the
    # length estimate's change from the side's end corner (W0's saving, or the merged waypoint's change)
    # rows ordered [W0/W1 side, its merged variant?, W2/W3 side (mirrored), its merged variant?] so that
    # the left and the right variants are contiguous blocks
    nl = 2 if left_merge is not None else 1
    V = nl + (2 if right_merge is not None else 1)
    rows = [(False, None)] + ([(False, left_merge)] if left_merge is not None else []) + [(True, None)] \
        + ([(True, right_merge)] if right_merge is not None else [])
    mirrored = [False] * nl + [True] * (V - nl)
    pinned = [False, True][:nl] + [False, True][:V - nl]
    merged = ([1] if left_merge is not None else []) + ([nl + 1] if right_merge is not None else [])
    base = np.empty((V, N))
    hneed = np.empty((V, N))  # least h from the climb-leg length: need * sin(theta)
    extra = np.empty((V, N))
    np.add(xlo, d, out=base[0])  # W0/W1 side: xlo + d
    np.subtract(d, xhi, out=base[nl])  # W2/W3 side (mirrored): d - xhi
    hneed[0] = hneed[nl] = need_sin
    extra[0] = extra[nl] = mds2
    if left_merge is not None:
        base[1] = 0.0
    if right_merge is not None:
        base[nl + 1] = -L
    if merged:  # the merged variants, one row each (1-D arithmetic: one or two rows)
        c4k = _const(c2)[3] / kappa
        sg, sv = _save_table(c2)
        for k in merged:
            mg = rows[k][1]
            gam = np.abs((th - mg["phi"] + math.pi) % (2.0 * math.pi) - math.pi)
            half = 0.5 * np.minimum(gam, math.pi - 1e-6)
            dA = c4k * np.tan(half) / np.cos(half)  # eq. (19) at the merged waypoint
            ok = (gam < math.pi - 1e-6) & (dA <= mg["length"] * (1.0 - 1e-9) - mg["d_far"])
            ex = (mg["d_old"] * mg["s_old"]) - dA * np.interp(gam, sg, sv, left=0.0) - ds  # save(gam, c2)
            ex[~ok] = np.inf
            extra[k] = ex
            np.multiply(dA + d, tab.sin, out=hneed[k])
    # chords of the W1 chain: x1 <= cot(beta) h + sgn xc + Q; W0 in the window: x1 >= base + h cot(theta);
    # so h >= (base - sgn xc - Q) / (cot(beta) - cot(theta)) for every chord and circle
    one = nc == 1 and tab.all_pos
    if one:  # the common case: edge axis first, no circle axis (the same float ops)
        x0c, y0c, r0 = xcl[0], ycl[0], Rl[0]
        QT = (doffT - r0) * isbT - cbT * y0c  # (ne, N)
        u = base.copy()  # = base - sgn xc: sgn = +1 on the left rows, -1 on the mirrored ones (exact)
        u[:nl] -= x0c
        u[nl:] += x0c
        hreq = u[None, :, :] - QT[:, None, :]
        hreq *= idT[:, None, :]  # (ne, V, N)
        hmin = np.maximum.reduce(hreq, axis=0)  # = hreq.max(axis=0), without its Python wrapper
        np.maximum(hmin, hneed, out=hmin)
        P = neg_cot * y0c - r0 / tab.sin  # = -cot(theta) yc - R / sin(theta)  (N,)
        if -r0 < y0c < 0.0:
            w = math.sqrt(max(r0 * r0 - y0c * y0c, 0.0))
            if y0c < 0.0 and abs(y0c) < r0:
                np.maximum(P, -w, out=P, where=tab.cos * w + tab.sin * y0c <= 0.0)
        hmin[u > P + 1e-12] = np.inf  # the climb line cuts the circle

        def x1_bounds(t):  # the climb line's and the chords' (cot beta, intercept) at angle t
            return P[t].item(), cbT[:, t].tolist(), QT[:, t].tolist()
    else:
        xc, yc, R = np.array(xcl), np.array(ycl), np.array(Rl)
        sgn = np.array([-1.0 if mir else 1.0 for mir in mirrored])
        Q = (d[:, None, None] * tab.off[:, :, None] - R[None, None, :]) * tab.inv_sin_beta[:, :, None] \
            - tab.cot_beta[:, :, None] * yc[None, None, :]  # (N, ne, nc)
        u = base[:, :, None] - sgn[:, None, None] * xc[None, None, :]  # (V, N, nc)
        num = u[:, :, None, :] - Q[None]
        if tab.all_pos:
            hreq = num * tab.inv_den[None, :, :, None]
        else:  # a chord parallel to the climb line: it asks num <= 0 whatever h
            hreq = np.where(tab.pos_den[None, :, :, None], num * tab.inv_den[None, :, :, None],
                            np.where(num <= 1e-12, -np.inf, np.inf))
        hmin = np.maximum(hreq.reshape(V, N, -1).max(axis=2), hneed)
        # the climb line through W0 and W1: its full line asks base <= sgn xc + P; or, when the circle reaches
        # below the leg and the climb is steeper than the circle's tangent at Pc1, the segment from W0 = Pc1
        # upwards, which asks only base <= sgn xc - w
        P = -tab.cot[:, None] * yc[None, :] - R[None, :] / tab.sin[:, None]  # (N, nc)
        if any(-r < y < 0.0 for y, r in zip(ycl, Rl, strict=True)):
            w = np.sqrt(np.maximum(R * R - yc * yc, 0.0))
            valid = (yc < 0.0)[None, :] & (np.abs(yc) < R)[None, :] & (tab.cos[:, None] * w + tab.sin[:, None] * yc
                                                                        <= 0.0)
            P = np.where(valid, np.maximum(P, -w[None, :]), P)
        climb_bad = (u > P[None] + 1e-12).any(axis=2)  # (V, N)
        hmin[climb_bad] = np.inf

        def x1_bounds(t):
            return P[t].tolist(), tab.cot_beta[t].tolist(), Q[t].tolist()
    # the (theta1, theta2) grid of every left x right variant pair, in float32: it only ranks the pairs
    # (the chosen pair's h and W positions are recomputed in float64 by place())
    f32 = np.float32
    h32 = hmin.astype(f32)
    np.maximum(h32, f32(h_top), out=h32)  # max(max(a, b), t) == max(max(a, t), max(b, t))
    H = np.maximum(h32[:nl, None, :, None], h32[None, nl:, None, :])  # (nl, nr, N, N)
    b32 = (base + d).astype(f32)
    e32 = extra.astype(f32)
    J = H * tab.ht_sum32
    J += e32[:nl, None, :, None]
    J += e32[None, nl:, None, :]
    H *= tab.cot_sum32
    H += b32[:nl, None, :, None]
    H += b32[None, nl:, None, :]  # now (base_l + d) + (base'_r + d) + h (cot1 + cot2): must be <= 0
    J[H > 0.0] = np.inf
    flat = J.ravel()
    li = list(range(nl))
    ri = list(range(nl, V))

    def place(f) -> Design:
        r, j = divmod(int(f), N)  # = np.unravel_index(f, J.shape), J (nl, nr, N, N)
        r, i = divmod(r, N)
        a_, b_ = divmod(r, V - nl)
        vl, vr = li[a_], ri[b_]
        h = max(float(hmin[vl, i]), float(hmin[vr, j]), h_top)
        pin_l, pin_r = pinned[vl], pinned[vr]

        def lim_x1(v, t):  # the least upper bound on W1's x from the climb line and the chords
            sv = -1.0 if mirrored[v] else 1.0
            Pt, cb, Qt = x1_bounds(t)
            if one:  # x1_bounds gives the one circle's values unwrapped (same sums as the general form)
                sx = sv * xcl[0]
                return min(sx + Pt + h * cot[t], min(c * h + sx + q for c, q in zip(cb, Qt, strict=True)))
            return min(min(sv * x + p for x, p in zip(xcl, Pt, strict=True)) + h * cot[t],
                       min(c * h + sv * x + q[m] for c, q in zip(cb, Qt, strict=True) for m, x in enumerate(xcl)))

        a1 = float(base[vl, i]) + h * cot[i]
        b1 = lim_x1(vl, i)
        b2 = -(float(base[vr, j]) + h * cot[j])
        a2 = -lim_x1(vr, j)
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
        x3 = L if pin_r else x2 + h * cot[j]
        return Design(thl[i], thl[j], h, (float(x0), float(x1), float(x2), float(x3)),
                      (pin_l, pin_r), estimates[f])

    estimates: dict[int, float] = {}

    def next_key():
        f = int(flat.argmin())  # (the method: np.argmin's dispatch costs more than the search)
        v = float(flat[f])
        if not math.isfinite(v):
            return None
        estimates[f] = v
        flat[f] = np.inf
        return f

    return CandidateList(next_key, place)


class CandidateList:
    """Up to MAX_CANDIDATES designs, best estimate first, each found and placed on first access; an
    item is None once the feasible pairs are exhausted."""

    def __init__(self, next_key, make):
        self._next, self._make, self._keys, self._done = next_key, make, [], {}

    def __len__(self) -> int:
        return MAX_CANDIDATES

    def __getitem__(self, k):
        while len(self._keys) <= k:
            key = self._next() if (not self._keys or self._keys[-1] is not None) else None
            self._keys.append(key)
        if self._keys[k] is None:
            return None
        if k not in self._done:
            self._done[k] = self._make(self._keys[k])
        return self._done[k]
