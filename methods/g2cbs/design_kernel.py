"""The compiled form (numba, cached on disk) of the detour design's hot path for one circle: the least heights
``detour._heights_one`` and the pair ranking ``detour._ranking``, in one pass of plain loops.

Those two numpy functions stay the readable reference: they run ~20 numpy calls on arrays of a few thousand
elements, and their call overhead is most of a ``g2cbs`` plan's design time. The kernel does the same float
operations in the same order on every element (float64 heights, float32 ranking; no fast-math, so no
reassociation or fused multiply-add), so its arrays equal the reference's bit for bit:
tests/test_g2cbs_kernel.py checks that over random scenarios and the edge cases (a circle reaching below the
leg, merged variants).

The kernel is compiled when this module is imported (a few seconds the first time), and numba caches the
machine code beside this module (or in numba's cache directory when that is not writable), so later
processes only load it (numba's import is most of that, about 0.4 s). Import time, not ``setup()``: the
harness imports a method's module before it starts the time limit of ``setup()`` and of the plan calls, so
neither a cold cache nor a loaded machine turns a first job into a timeout. ``warm_up()`` (called by the
methods' ``setup()``) only makes sure of it. Setting the environment variable ``UUVBENCH_NO_KERNEL=1`` (before
the import, or at any time to switch the kernel off) makes the design use the numpy reference (the same
results, slower), e.g. on a platform without numba.

Units and frames as in ``methods.g2cbs.detour``: metres, the leg's normalised frame.
"""

from __future__ import annotations

import math
import os

import numpy as np

__all__ = ["enabled", "heights_and_ranking", "warm_up"]

_KERNEL = None
# one signature, compiled eagerly: every array argument read-only and strided (the table's arrays are frozen,
# its tails are slices), which any float array of the right dtype and rank converts to


def _signature(nb):
    t = nb.types
    f8, f4 = t.float64, t.float32

    def ro(dtype, ndim):
        return t.Array(dtype, ndim, "A", readonly=True)

    a2, a1 = ro(f8, 2), ro(f8, 1)
    out = t.Tuple((t.Array(f8, 2, "C"), t.Array(f8, 2, "C"), t.Array(f8, 1, "C"), t.Array(f4, 1, "C")))
    return out(a2, a2, a2, a2, a2, a2, t.int64, f8, f8, f8, a1, a1, a1, t.boolean, f8, a2, a1, ro(f4, 2),
               ro(f4, 2), f8)


def _wanted() -> bool:
    return os.environ.get("UUVBENCH_NO_KERNEL", "") in ("", "0")


def enabled() -> bool:
    """Whether the design uses the compiled kernel (numba importable and ``UUVBENCH_NO_KERNEL`` not set)."""
    return _wanted() and _load() is not None


def _load():
    global _KERNEL
    if _KERNEL is None:
        try:
            import numba
        except ImportError:  # pragma: no cover - numba is a dependency; without it the reference runs
            _KERNEL = False
        else:
            _KERNEL = numba.njit(_signature(numba), cache=True, nogil=True)(_kernel)
    return _KERNEL or None


def _kernel(doffT, isbT, cbT, idT, base, hneed, nl, x0c, y0c, r0, neg_cot, sin, cos, wcase, w, extra, d,
            ht32, cs32, htop):  # pragma: no cover - compiled by numba (the same code runs in the tests' check)
    """hmin (V, N), the chord intercepts QT (ne, N), the climb-line bound P (N,) and the flat ranking J
    (nl * nr * N * N,) float32; the element formulas of ``detour._heights_one`` and ``detour._ranking``."""
    ne, N = doffT.shape
    V = base.shape[0]
    QT = np.empty((ne, N))
    for e in range(ne):
        for t in range(N):
            QT[e, t] = (doffT[e, t] - r0) * isbT[e, t] - cbT[e, t] * y0c
    P = np.empty(N)
    for t in range(N):
        P[t] = neg_cot[t] * y0c - r0 / sin[t]
        if wcase and cos[t] * w + sin[t] * y0c <= 0.0:
            P[t] = max(P[t], -w)
    hmin = np.empty((V, N))
    for r in range(V):
        for t in range(N):
            u = base[r, t] - x0c if r < nl else base[r, t] + x0c
            m = (u - QT[0, t]) * idT[0, t]
            for e in range(1, ne):
                m = max(m, (u - QT[e, t]) * idT[e, t])
            m = max(m, hneed[r, t])
            if u > P[t] + 1e-12:
                m = np.inf
            hmin[r, t] = m
    nr = V - nl
    J = np.empty(nl * nr * N * N, dtype=np.float32)
    top = np.float32(htop)
    inf32 = np.float32(np.inf)
    k = 0
    for a in range(nl):
        for b in range(nr):
            rb = nl + b
            for i in range(N):
                hl = max(np.float32(hmin[a, i]), top)
                el = np.float32(extra[a, i])
                bl = np.float32(base[a, i] + d[i])
                for j in range(N):
                    H = max(hl, max(np.float32(hmin[rb, j]), top))
                    Jv = H * ht32[i, j]
                    Jv += el
                    Jv += np.float32(extra[rb, j])
                    Hc = H * cs32[i, j]
                    Hc += bl
                    Hc += np.float32(base[rb, j] + d[j])
                    J[k] = inf32 if Hc > 0.0 else Jv
                    k += 1
    return hmin, QT, P, J


def heights_and_ranking(v, rows, c) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(hmin, QT, P, J) for the table view ``v``, the design rows ``rows`` and one circle ``c`` (the
    ``detour`` types) whose table has every chord flatter than its climb line: the arrays
    ``detour._heights_one`` and ``detour._ranking`` compute."""
    tab = v.tab
    y0c, r0 = c.y[0], c.R[0]
    wcase = -r0 < y0c < 0.0
    w = math.sqrt(max(r0 * r0 - y0c * y0c, 0.0)) if wcase else 0.0
    return _load()(v.doffT, v.isbT, v.cbT, v.idT, rows.base, rows.hneed, rows.nl, c.x[0], y0c, r0, v.neg_cot,
                   tab.sin, tab.cos, wcase, w, rows.extra, v.d, tab.ht_sum32, tab.cot_sum32, c.top)


def warm_up() -> bool:
    """Compile the kernel, or load it from the cache, if the import did not (once per process); True when the
    design uses it."""
    return enabled()


if _wanted():
    _load()
