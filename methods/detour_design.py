"""Closed-form placement of one detour (the trapezoid W0..W3) in a leg frame, for the corrected G2CBS
avoidance strategy (``methods.g2cbs_corrected``, method ``g2cbs``; derivation in docs/g2cbs-corrected.md).

``design_candidates`` ranks every (theta1, theta2) pair of the chain table (and the variants with W0 / W3 on
the leg's waypoints) by the estimated length change and places the best ones on demand. Frame: the leg's,
normalised so that the detour goes towards +y; metres, radians.
"""

from __future__ import annotations

import math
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
    xc, yc, R = circles[:, 0], circles[:, 1], circles[:, 2] + DESIGN_MARGIN
    h_top = max(float(np.max(yc + R)), 1e-9)
    # a climb or descent shallower than atan(h_top / leg length) cannot fit: drop those angles (pruning only)
    i0 = max(int(np.searchsorted(tab.theta, math.atan2(h_top, max(L, 1e-9)))) - 1, 0)
    if i0 > 0:
        tab = tab.tail(i0)
    th = tab.theta
    N = len(th)
    d = tab.dk / kappa
    ds = d * tab.save
    # variants (rows): 0 = W0/W1 side, 1 = W2/W3 side (mirrored), then the merged W0 / W3 variants.
    # base: W0 must stay right of it (x1 >= base + h cot theta); need: least climb-leg length; extra: the
    # length estimate's change from the side's end corner (W0's saving, or the merged waypoint's change)
    # rows ordered [W0/W1 side, its merged variant?, W2/W3 side (mirrored), its merged variant?] so that
    # the left and the right variants are contiguous blocks
    rows = [(False, None)] + ([(False, left_merge)] if left_merge is not None else []) + [(True, None)] \
        + ([(True, right_merge)] if right_merge is not None else [])
    V = len(rows)
    nl = 2 if left_merge is not None else 1
    mirrored = [mir for mir, _ in rows]
    pinned = [mg is not None for _, mg in rows]
    base = np.empty((V, N))
    need = np.empty((V, N))
    extra = np.empty((V, N))
    for k, (mir, mg) in enumerate(rows):
        if mg is None:
            base[k] = (d - xhi) if mir else (xlo + d)
            need[k] = 2.0 * d
            extra[k] = -2.0 * ds
            continue
        gam = np.abs((th - mg["phi"] + math.pi) % (2.0 * math.pi) - math.pi)
        half = 0.5 * np.minimum(gam, math.pi - 1e-6)
        dA = (_const(c2)[3] / kappa) * np.tan(half) / np.cos(half)  # eq. (19) at the merged waypoint
        ok = (gam < math.pi - 1e-6) & (dA <= mg["length"] * (1.0 - 1e-9) - mg["d_far"])
        extra[k] = np.where(ok, mg["d_old"] * mg["s_old"] - dA * save(gam, c2) - ds, np.inf)
        base[k] = -L if mir else 0.0
        need[k] = dA + d
    sgn = np.where(mirrored, -1.0, 1.0)
    # chords of the W1 chain: x1 <= cot(beta) h + sgn xc + Q; W0 in the window: x1 >= base + h cot(theta);
    # so h >= (base - sgn xc - Q) / (cot(beta) - cot(theta)) for every chord and circle
    Q = (d[:, None, None] * tab.off[:, :, None] - R[None, None, :]) * tab.inv_sin_beta[:, :, None] \
        - tab.cot_beta[:, :, None] * yc[None, None, :]  # (N, ne, nc)
    u = base[:, :, None] - sgn[:, None, None] * xc[None, None, :]  # (V, N, nc)
    num = u[:, :, None, :] - Q[None]
    if tab.all_pos:
        hreq = num * tab.inv_den[None, :, :, None]
    else:  # a chord parallel to the climb line: it asks num <= 0 whatever h
        hreq = np.where(tab.pos_den[None, :, :, None], num * tab.inv_den[None, :, :, None],
                        np.where(num <= 1e-12, -np.inf, np.inf))
    hmin = np.maximum(hreq.reshape(V, N, -1).max(axis=2), need * tab.sin[None, :])
    # the climb line through W0 and W1: its full line asks base <= sgn xc + P; or, when the circle reaches
    # below the leg and the climb is steeper than the circle's tangent at Pc1, the segment from W0 = Pc1
    # upwards, which asks only base <= sgn xc - w
    P = -tab.cot[:, None] * yc[None, :] - R[None, :] / tab.sin[:, None]  # (N, nc)
    if any(-r < y < 0.0 for y, r in zip(yc.tolist(), R.tolist(), strict=True)):
        w = np.sqrt(np.maximum(R * R - yc * yc, 0.0))
        valid = (yc < 0.0)[None, :] & (np.abs(yc) < R)[None, :] & (tab.cos[:, None] * w + tab.sin[:, None] * yc
                                                                    <= 0.0)
        P = np.where(valid, np.maximum(P, -w[None, :]), P)
    climb_bad = (u > P[None] + 1e-12).any(axis=2)  # (V, N)
    hmin[climb_bad] = np.inf
    ic_climb = sgn[:, None, None] * xc[None, None, :] + P[None]  # for place()
    # the (theta1, theta2) grid of every left x right variant pair, in float32: it only ranks the pairs
    # (the chosen pair's h and W positions are recomputed in float64 by place())
    f32 = np.float32
    h32 = hmin.astype(f32)
    H = np.maximum(h32[:nl, None, :, None], h32[None, nl:, None, :])  # (nl, nr, N, N)
    np.maximum(H, f32(h_top), out=H)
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
    cot = tab.cot

    def place(f) -> Design:
        a_, b_, i, j = np.unravel_index(int(f), J.shape)
        vl, vr = li[a_], ri[b_]
        h = max(float(hmin[vl, i]), float(hmin[vr, j]), h_top)
        pin_l, pin_r = pinned[vl], pinned[vr]
        a1 = base[vl, i] + h * cot[i]
        b1 = min(float(np.min(ic_climb[vl, i])) + h * cot[i],
                 float(np.min(tab.cot_beta[i][:, None] * h + sgn[vl] * xc[None, :] + Q[i])))
        b2 = -(base[vr, j] + h * cot[j])
        a2 = -min(float(np.min(ic_climb[vr, j])) + h * cot[j],
                  float(np.min(tab.cot_beta[j][:, None] * h + sgn[vr] * xc[None, :] + Q[j])))
        wneed = d[i] + d[j]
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
        return Design(float(th[i]), float(th[j]), h, (float(x0), float(x1), float(x2), float(x3)),
                      (pin_l, pin_r), estimates[f])

    estimates: dict[int, float] = {}

    def next_key():
        f = int(np.argmin(flat))
        if not np.isfinite(flat[f]):
            return None
        estimates[f] = float(flat[f])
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
