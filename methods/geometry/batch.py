"""Exact maxima of |curvature| and |d curvature / ds| over many Bézier pieces at once (issue 18).

The same algorithm as ``Bezier.max_abs_curvature`` / ``Bezier.max_abs_curvature_rate`` (dense samples, the
real roots of the stationary-point polynomial, nested 9-point refinement grids), with every step done for all
pieces of one degree together: the samples in one (pieces, 65) array, the stationary-point polynomials of all
pieces stacked and their companion matrices solved in one batched eigenvalue call, the refinement brackets of
every piece in one array. Every arithmetic operation on a piece's numbers is the one the scalar method does,
in the same order, so the results are the scalar ones bit for bit (tested on random cubics and near-cusps).

A piece's dense samples are its ``Bezier._sample_grid()``: the 65 uniform parameters for a piece with no
interior speed minimum and no slow end (decided here for all pieces at once, by the scalar tests), the grid
with its clusters otherwise (the interior speed minima it needs are found for all such pieces in one batch
too). A piece of degree < 2 goes to its own scalar methods, and so does one with a stationary-point
polynomial without a finite non-zero coefficient.

Arc lengths likewise (``prime_lengths``): the Gauss-Legendre panels of ``Bezier._panels`` for all pieces at
once, stored in each piece's cache, for the pieces whose quadrature converges at the first split (the common
case); the others keep computing their own.

Units: curvature 1/m, its rate 1/m^2, lengths m; parameters t in [0, 1].
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .bezier import _GL_W, _GL_X, _N_PANELS, _SCAN, Bezier

__all__ = ["curvature_maxima", "max_abs_curvatures", "max_abs_curvature_rates", "prime_lengths", "end_curvatures"]

_GRID65 = np.linspace(0.0, 1.0, 65)
_GRID9 = np.linspace(0.0, 1.0, 9)
_ENDS = np.array([0.0, 0.5, 1.0])


def _horner(C: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Stacked power-basis polynomials C (P, m, 2) at parameters t (P, K): (P, K, 2), by the operations of
    ``Bezier._horner`` (the leading row times t, plus the next row, times t, ...)."""
    tt = t[:, :, None]
    if C.shape[1] == 1:
        return np.broadcast_to(C[:, -1, None, :], (t.shape[0], t.shape[1], 2))
    out = C[:, -1, None, :] * tt
    out += C[:, -2, None, :]
    for j in range(C.shape[1] - 3, -1, -1):
        out *= tt
        out += C[:, j, None, :]
    return out


def _both(C1: np.ndarray, C2: np.ndarray, C3: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """|curvature| (1/m) and |d curvature / ds| (1/m^2) at t (P, K), by the operations of
    ``Bezier.curvature_t`` and ``Bezier.curvature_rate_t``."""
    d1, d2, d3 = _horner(C1, t), _horner(C2, t), _horner(C3, t)
    x1, y1, x2, y2 = d1[..., 0], d1[..., 1], d2[..., 0], d2[..., 1]
    num = x1 * y2 - y1 * x2
    D = x1 ** 2 + y1 ** 2
    den = D ** 1.5
    dN = x1 * d3[..., 1] - y1 * d3[..., 0]
    dD = 2.0 * (x1 * x2 + y1 * y2)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        k = np.where(den > 0, num / np.where(den > 0, den, 1.0), np.inf * np.sign(num + 0.0))
        dk_dt = dN / D**1.5 - 1.5 * num * dD / D**2.5
        return np.abs(k), np.abs(dk_dt / np.sqrt(D))


def _conv(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Row-wise polynomial products of A (P, m) and B (P, n): (P, m + n - 1), each output coefficient summed
    in increasing index of the longer factor (A when of equal length): the order of ``np.convolve``."""
    if B.shape[1] > A.shape[1]:
        A, B = B, A
    m, n = A.shape[1], B.shape[1]
    out = np.empty((A.shape[0], m + n - 1))
    for k in range(m + n - 1):
        lo, hi = max(0, k - n + 1), min(k, m - 1)
        acc = A[:, lo] * B[:, k - lo]
        for i in range(lo + 1, hi + 1):
            acc = acc + A[:, i] * B[:, k - i]
        out[:, k] = acc
    return out


def _sub(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a - b for stacked coefficient rows of any lengths (as ``bezier._poly_sub``: 0 + a, then - b)."""
    n = max(a.shape[1], b.shape[1])
    out = np.zeros((a.shape[0], n))
    out[:, : a.shape[1]] += a
    out[:, : b.shape[1]] -= b
    return out


def _polys(C1: np.ndarray, C2: np.ndarray, C3: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per piece, by the products of ``Bezier._curvature_polys`` in the same order: S (dk/dt = S / D^(5/2)),
    T (d/dt dk/ds = 0 at its roots, ``Bezier._curvature_rate_stationary``) and D = |B'|^2."""
    x1, y1, x2, y2, x3, y3 = C1[..., 0], C1[..., 1], C2[..., 0], C2[..., 1], C3[..., 0], C3[..., 1]
    cr12 = _conv(x1, y2) - _conv(y1, x2)
    cr13 = _conv(x1, y3) - _conv(y1, x3)
    D = _conv(x1, x1) + _conv(y1, y1)
    dot12 = _conv(x1, x2) + _conv(y1, y2)
    S = _sub(_conv(cr13, D), 3.0 * _conv(cr12, dot12))
    dS = S[:, 1:] * np.arange(1, S.shape[1]) if S.shape[1] > 1 else np.zeros((S.shape[0], 1))
    T = _sub(_conv(dS, D), 3.0 * _conv(S, 2.0 * dot12))
    return S, T, D


def _roots(polys: np.ndarray, imag_tol: float, lo: float = 0.0,
           hi: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The real roots in [lo, hi] of every row of ``polys`` as ``bezier._roots_in_unit`` finds them (scaled
    by the largest |coefficient|, leading ones below 1e-13 of it dropped, companion-matrix eigenvalues), in
    one batched eigenvalue call per trimmed degree: (roots, their rows), and per row whether it has no finite
    non-zero coefficient (left to the scalar method)."""
    A = np.abs(polys)
    scale = np.max(A, axis=1)
    degenerate = ~np.isfinite(scale) | (scale == 0.0)
    kept = np.where(A > 1e-13 * scale[:, None], np.arange(polys.shape[1])[None, :], -1).max(axis=1) + 1
    roots, owners = [], []
    for n in np.unique(kept[~degenerate]):
        if n < 2:
            continue
        rows = np.nonzero((kept == n) & ~degenerate)[0]
        c = polys[rows, :n] / scale[rows, None]
        if n == 2:
            r = (-c[:, 0] / c[:, 1])[:, None]
        else:
            deg = n - 1
            mat = np.zeros((len(rows), deg, deg))
            mat[:, np.arange(1, deg), np.arange(deg - 1)] = 1.0
            mat[:, :, -1] -= c[:, :-1] / c[:, -1:]
            r = np.linalg.eigvals(mat)
        re = r.real
        ok = (np.abs(r.imag) < imag_tol) & (re >= lo) & (re <= hi)
        roots.append(re[ok])
        owners.append(np.broadcast_to(rows[:, None], r.shape)[ok])
    if not roots:
        return np.zeros(0), np.zeros(0, dtype=int), degenerate
    return np.concatenate(roots), np.concatenate(owners), degenerate


def _prime_speed_minima(pieces: Sequence[Bezier], D: np.ndarray, one_sign: np.ndarray) -> None:
    """Store ``Bezier._speed_minima`` of the pieces whose scan changes sign (the others have none): the roots
    of d|B'|^2/dt in (1e-9, 1 - 1e-9), found as the scalar property finds them, all in one batch."""
    idx = np.nonzero(~one_sign)[0]
    idx = [i for i in idx.tolist() if "_speed_minima" not in pieces[i].__dict__]
    if not idx:
        return
    der = D[idx, 1:] * np.arange(1, D.shape[1])
    r, own, degenerate = _roots(der, 1e-9, 1e-9, 1.0 - 1e-9)
    for k, i in enumerate(idx):
        if not degenerate[k]:
            pieces[i].__dict__["_speed_minima"] = np.sort(r[own == k])


def _no_speed_minimum(D: np.ndarray) -> np.ndarray:
    """Per piece: the derivative of D = |B'|^2 keeps one sign on the 33-point scan, so that
    ``Bezier._speed_minima`` finds no interior speed minimum (its test, by its operations)."""
    der = D[:, 1:] * np.arange(1, D.shape[1])
    scan = np.zeros((len(der), len(_SCAN))) + der[:, -1:]
    for i in range(der.shape[1] - 2, -1, -1):
        scan = der[:, i:i + 1] + scan * _SCAN[None, :]
    return np.all(scan > 0, axis=1) | np.all(scan < 0, axis=1)


def _regular(C1: np.ndarray, D: np.ndarray) -> np.ndarray:
    """Per piece: whether its sample grid is the 65 uniform parameters only: no interior speed minimum
    (``_no_speed_minimum``) and neither end slower than a tenth of the largest of the speeds at t = 0, 0.5,
    1 (``Bezier._sample_grid``)."""
    one_sign = _no_speed_minimum(D)
    d = _horner(C1, np.broadcast_to(_ENDS, (len(C1), 3)))
    sp = np.hypot(d[..., 0], d[..., 1])
    top = np.maximum(sp.max(axis=1), 1e-300)
    slow_end = (sp[:, 0] < 0.1 * top) | (sp[:, 2] < 0.1 * top)
    return one_sign & ~slow_end


def _batch(pieces: Sequence[Bezier]) -> tuple[np.ndarray, np.ndarray]:
    """(2, P) maxima (|kappa|, |dk/ds|) of pieces all of one degree >= 2, and per piece whether it is left to
    the scalar methods. Reason for the length: the one algorithm of ``Bezier._max_abs_at`` for every piece and
    both quantities at once, kept in one place so that it reads as the scalar one."""
    P = len(pieces)
    C1 = np.stack([b._c1 for b in pieces])
    C2 = np.stack([b._c2 for b in pieces])
    C3 = np.stack([b._c3 for b in pieces])
    S, T, D = _polys(C1, C2, C3)
    rk, ok_, amb_k = _roots(S, 1e-5)
    rr, or_, amb_r = _roots(T, 1e-5)
    scalar = amb_k | amb_r
    regular = _regular(C1, D)
    _prime_speed_minima(pieces, D, _no_speed_minimum(D))
    grids = [_GRID65 if regular[i] else pieces[i]._sample_grid() for i in range(P)]
    sizes = np.array([len(g) for g in grids])
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    tg = np.concatenate(grids)
    og = np.repeat(np.arange(P), sizes)
    vk, vr = _both(C1[og], C2[og], C3[og], tg[:, None])
    V = np.stack([vk[:, 0], vr[:, 0]])                      # (2, N): samples of both quantities
    finite = np.logical_and.reduceat(np.isfinite(V), starts, axis=1)
    best = np.where(finite, np.maximum.reduceat(np.where(np.isfinite(V), V, 0.0), starts, axis=1), math.inf)
    # interior sampled local maxima of at least half the piece's sampled maximum
    j = np.nonzero(np.diff(og, prepend=-1, append=-1)[:-1] == 0)[0]   # not the first sample of a piece
    j = j[(j + 1 < len(og))]
    j = j[og[j + 1] == og[j]]                                          # nor the last
    Vj = V[:, j]
    pk = (Vj >= V[:, j - 1]) & (Vj >= V[:, j + 1]) & (Vj >= 0.5 * best[:, og[j]])
    kind_l, own_l, lo_l, hi_l = [], [], [], []
    for q, (r, o) in enumerate(((rk, ok_), (rr, or_))):
        kind_l += [np.full(len(r), q), np.full(int(pk[q].sum()), q)]
        own_l += [o, og[j[pk[q]]]]
        lo_l += [r - 1e-6, tg[j[pk[q]] - 1]]
        hi_l += [r + 1e-6, tg[j[pk[q]] + 1]]
    kind, own = np.concatenate(kind_l).astype(int), np.concatenate(own_l).astype(int)
    lo, hi = np.clip(np.concatenate(lo_l), 0.0, 1.0), np.clip(np.concatenate(hi_l), 0.0, 1.0)
    has_peaks = np.stack([np.bincount(og[j[pk[q]]], minlength=P) > 0 for q in (0, 1)])
    rounds = np.where(has_peaks[kind, own], 16, 8)
    rounds[scalar[own] | ~np.isfinite(best[kind, own])] = 0
    flat = best.reshape(-1)
    for k in range(16):
        act = np.nonzero(rounds > k)[0]
        if act.size == 0:
            break
        a_lo, a_hi, o = lo[act], hi[act], own[act]
        pts = a_lo[:, None] + (a_hi - a_lo)[:, None] * _GRID9[None, :]
        vk, vr = _both(C1[o], C2[o], C3[o], pts)
        vals = np.where((kind[act] == 0)[:, None], vk, vr)
        fin = np.all(np.isfinite(vals), axis=1)
        idx = kind[act] * P + o
        if not fin.all():
            flat[idx[~fin]] = math.inf
            rounds[np.isin(kind * P + own, idx[~fin])] = 0
        np.maximum.at(flat, idx[fin], vals[fin].max(axis=1))
        centre = pts[np.arange(len(act)), np.argmax(vals, axis=1)]
        half = (a_hi - a_lo) / 8.0
        lo[act], hi[act] = np.maximum(centre - half, 0.0), np.minimum(centre + half, 1.0)
    return best, scalar


def curvature_maxima(pieces: Sequence[Bezier]) -> tuple[np.ndarray, np.ndarray]:
    """Per Bézier: exact max |curvature| (1/m) and max |d curvature / ds| (1/m^2), equal to its
    ``max_abs_curvature()`` and ``max_abs_curvature_rate()`` (inf at a cusp)."""
    out = np.empty((2, len(pieces)))
    by_degree: dict[int, list[int]] = {}
    for i, b in enumerate(pieces):
        by_degree.setdefault(b.degree if b.degree >= 2 else -1, []).append(i)
    for deg, idx in by_degree.items():
        if deg < 2:
            vals, scalar = np.zeros((2, len(idx))), np.ones(len(idx), dtype=bool)
        else:
            vals, scalar = _batch([pieces[i] for i in idx])
        for k in np.nonzero(scalar)[0]:
            b = pieces[idx[k]]
            vals[:, k] = (b.max_abs_curvature(), b.max_abs_curvature_rate())
        out[:, idx] = vals
    return out[0], out[1]


def max_abs_curvatures(pieces: Sequence[Bezier]) -> np.ndarray:
    """Exact max |curvature| (1/m) of each Bézier, equal to its ``max_abs_curvature()`` (inf at a cusp)."""
    return curvature_maxima(pieces)[0]


def max_abs_curvature_rates(pieces: Sequence[Bezier]) -> np.ndarray:
    """Exact max |d curvature / ds| (1/m^2) of each Bézier, equal to its ``max_abs_curvature_rate()``."""
    return curvature_maxima(pieces)[1]


_EDGES = np.linspace(0.0, 1.0, _N_PANELS + 1)
_A, _B = _EDGES[:-1], _EDGES[1:]
_M = 0.5 * (_A + _B)
_A2, _B2 = np.concatenate([_A, _M]), np.concatenate([_M, _B])
_NODES1 = (_A[:, None] + (_B - _A)[:, None] * _GL_X[None, :]).ravel()
_NODES2 = (_A2[:, None] + (_B2 - _A2)[:, None] * _GL_X[None, :]).ravel()
_EDGES2 = np.concatenate([np.sort(_A2), [1.0]])
_EDGES2.flags.writeable = False


def _gl(C1: np.ndarray, nodes: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Gauss-Legendre estimates (P, panels) of the arc length over panels of widths h, from the speeds at
    their nodes, as ``Bezier._gl`` (a (panels, 10) matrix-vector product per piece: one product over the
    stacked rows, which gives each row the same value when the panels per piece are a multiple of 4)."""
    d = _horner(C1, np.broadcast_to(nodes, (len(C1), len(nodes))))
    sp = np.hypot(d[..., 0], d[..., 1])
    return h * (sp.reshape(-1, len(_GL_W)) @ _GL_W).reshape(len(C1), -1)


def prime_lengths(pieces: Sequence[Bezier]) -> None:
    """Compute the arc-length panels (``Bezier._panels``) of the Béziers that have none yet, all together, and
    store them in their caches: for a piece with no interior speed minimum whose 8 uniform panels all pass
    the first split test, the panels and cumulative lengths the scalar quadrature finds (the same
    operations; checked bit for bit in the tests). Every other piece is left to compute its own on first use
    (a speed minimum adds panel edges; a failed split refines further)."""
    todo: dict[int, list[Bezier]] = {}
    for b in pieces:
        if "_panels" not in b.__dict__ and b.degree >= 2:
            todo.setdefault(b.degree, []).append(b)
    for group in todo.values():
        C1 = np.stack([b._c1 for b in group])
        x1, y1 = C1[..., 0], C1[..., 1]
        D = _conv(x1, x1) + _conv(y1, y1)
        regular = _no_speed_minimum(D)
        _prime_speed_minima(group, D, regular)  # what the others' own quadrature starts from
        with np.errstate(invalid="ignore", over="ignore"):
            whole = _gl(C1, _NODES1, _B - _A)
            both = _gl(C1, _NODES2, _B2 - _A2)
        n = _N_PANELS
        left, right = both[:, :n], both[:, n:]
        halves = left + right
        if n == 8:  # the pairwise order of np.sum over 8 values
            total = ((halves[:, 0] + halves[:, 1]) + (halves[:, 2] + halves[:, 3])) + \
                    ((halves[:, 4] + halves[:, 5]) + (halves[:, 6] + halves[:, 7]))
        else:  # pragma: no cover - the panel count is a module constant
            total = np.array([np.sum(h) for h in halves])
        tol = 1e-13 * np.maximum(total, 1e-300) / n
        ok = regular & np.all(np.isfinite(whole), axis=1) & np.all(np.abs(whole - halves) <= tol[:, None], axis=1)
        vals = np.empty((len(group), 2 * n))
        vals[:, 0::2], vals[:, 1::2] = left, right
        cum = np.concatenate([np.zeros((len(group), 1)), np.cumsum(vals, axis=1)], axis=1)
        for k in np.nonzero(ok)[0]:
            group[k].__dict__["_panels"] = (_EDGES2, cum[k])


def end_curvatures(pieces: Sequence[Bezier]) -> np.ndarray:
    """Signed curvature (1/m) at t = 0 and t = 1 of each Bézier (k, 2): its ``start_curvature`` and
    ``end_curvature``, by the operations of ``Bezier.curvature_t``, all pieces of one degree together."""
    out = np.empty((len(pieces), 2))
    by_degree: dict[int, list[int]] = {}
    for i, b in enumerate(pieces):
        by_degree.setdefault(b.degree, []).append(i)
    ends = np.array([[0.0, 1.0]])
    for idx in by_degree.values():
        C1 = np.stack([pieces[i]._c1 for i in idx])
        C2 = np.stack([pieces[i]._c2 for i in idx])
        d1, d2 = _horner(C1, np.repeat(ends, len(idx), axis=0)), _horner(C2, np.repeat(ends, len(idx), axis=0))
        num = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
        den = (d1[..., 0] ** 2 + d1[..., 1] ** 2) ** 1.5
        with np.errstate(divide="ignore", invalid="ignore"):
            out[idx] = np.where(den > 0, num / np.where(den > 0, den, 1.0), np.inf * np.sign(num + 0.0))
    return out
