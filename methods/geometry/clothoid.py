"""A clothoid (Euler spiral) piece: curvature linear in arc length, everything else exact.

Frame and units: the planar frame of every piece (metres, headings in radians CCW from +x, curvature in 1/m
positive to the left, curvature rate in 1/m^2).

A clothoid starting at ``start`` with heading theta0, curvature k0 and curvature rate dk, of length L:

    kappa(s) = k0 + dk s,    theta(s) = theta0 + k0 s + dk s^2 / 2,    z(s) = z0 + integral_0^s e^{i theta(t)} dt

with z = x + i y. Length, heading and curvature are these formulas; max |kappa| = max(|k0|, |k0 + dk L|)
and |dkappa/ds| = |dk| (curvature is linear).

Position: an exact power series on panels
-----------------------------------------
The piece is cut into n equal panels of length h with x = kb h <= 1/2 and y = |dk| h^2 <= 1/2, kb =
max |kappa|. On a panel starting at s_a (curvature k_a), z(s_a + tau) = z(s_a) + e^{i theta(s_a)} F(tau) with
f(tau) = e^{i (k_a tau + dk tau^2 / 2)} = sum_m a_m tau^m. Since f' = i (k_a + dk tau) f, the coefficients obey

    a_0 = 1,  a_1 = i k_a,  (m + 1) a_{m+1} = i (k_a a_m + dk a_{m-1}),

and F(tau) = sum_m a_m tau^{m+1} / (m + 1). The series of exp(|k_a| tau + |dk| tau^2 / 2), whose coefficients A_m
obey the same recurrence with absolute values, majorises it (|a_m| <= A_m by induction), so the truncation
error after ``SERIES_TERMS`` terms is at most h times the tail of that majorant at x = y = 1/2, below 2^-60
(``SERIES_TAIL`` is computed at import). The series is entire: it holds for arcs (dk = 0), lines and tiny
rates alike, where the Fresnel-integral form cancels catastrophically (its argument is k0 / sqrt(|dk|)).

Distance to a point: branch and bound over the continuous curve
--------------------------------------------------------------
For s in [m - w, m + w], |z(s) - z(m) - (s - m) T(m)| <= integral |theta(t) - theta(m)| dt <= kb w^2 / 2 (|e^{ia} -
e^{ib}| <= |a - b|, kb = max |kappa| on the interval), and z(m) + (s - m) T(m) lies on the tangent segment
m +- w. So dist(p, curve on the interval) >= dist(p, segment) - kb w^2 / 2, and >= |p - z(m)| - w (the curve is
1-Lipschitz in s). Intervals whose bound exceeds the best distance found are discarded, the others halved,
until every survivor is within ``DIST_TOL`` of the best. An interval on which f(s) = (z - p) . T is increasing
is solved directly: f' = 1 + kappa g with g = (z - p) . N, and g' = -kappa f, so g stays within kb (|p - z(m)| +
w) w of g(m) on the interval and kappa between its end values; when every product of those bounds is above -1,
f' > 0, f has at most one root, and that is the unique minimum of the distance on the interval (bracketed by
the signs of f at the ends, then safeguarded Newton).
"""

from __future__ import annotations

import cmath
import math

import numpy as np

from .piece import GeometryError, Piece, frozen, wrap_angle

__all__ = ["Clothoid", "SERIES_TERMS", "SERIES_TAIL", "DIST_TOL"]


def _majorant_terms(x: float, y: float, count: int) -> list[float]:
    """b_m = A_m h^m of the majorant exp(x u + y u^2 / 2), u = tau / h (see the module docstring)."""
    b = [1.0, x]
    for m in range(1, count):
        b.append((x * b[m] + y * b[m - 1]) / (m + 1))
    return b


def _series_terms() -> tuple[int, float]:
    b = _majorant_terms(0.5, 0.5, 80)
    for M in range(4, 70):
        tail = sum(b[m] / (m + 1) for m in range(M + 1, 80))
        if tail < 2.0 ** -60:
            return M + 1, tail
    raise AssertionError("the clothoid series did not converge")  # pragma: no cover


#: terms of the panel series, and the bound on its relative truncation error (of the panel length)
SERIES_TERMS, SERIES_TAIL = _series_terms()
#: the distance branch and bound stops when every surviving interval is within this of the best (m)
DIST_TOL = 1e-12
_MAX_LEVELS = 80
#: the search stops splitting beyond this many live intervals (only a point near the centre of curvature
#: of an arc-like stretch, where the distance is flat to second order, keeps that many alive)
_MAX_LIVE = 2048


def _finite(value, what: str) -> float:
    if isinstance(value, bool):
        raise GeometryError(f"{what} must be a real number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise GeometryError(f"{what} must be a real number, got {value!r}") from None
    if not math.isfinite(v):
        raise GeometryError(f"{what} must be finite, got {value!r}")
    return v


class Clothoid(Piece):
    """Clothoid from ``start`` (x, y) m with ``heading`` (rad), ``curvature`` k0 (1/m) at the start, curvature
    ``rate`` dk (1/m^2) and ``length`` L > 0 (m): kappa(s) = k0 + dk s. See the module docstring for the exact
    position series and the distance bounds. ``params`` gives back the six defining floats."""

    def __init__(self, start, heading: float, curvature: float, rate: float, length: float):
        p = np.asarray(start, dtype=float)
        if p.shape != (2,) or not np.all(np.isfinite(p)):
            raise GeometryError(f"Clothoid start must be a finite point (x, y) in metres, got {start!r}")
        self._x0, self._y0 = float(p[0]), float(p[1])
        self.theta0 = _finite(heading, "Clothoid heading (rad)")
        self.k0 = _finite(curvature, "Clothoid curvature (1/m)")
        self.dk = _finite(rate, "Clothoid curvature rate (1/m^2)")
        L = _finite(length, "Clothoid length (m)")
        if L <= 0.0:
            raise GeometryError(f"Clothoid length must be > 0 m, got {L!r}")
        self._L = L
        self.k1 = self.k0 + self.dk * L
        kb = max(abs(self.k0), abs(self.k1))
        n = max(1, math.ceil(L * max(2.0 * kb, math.sqrt(2.0 * abs(self.dk)))))
        self._h = L / n
        self._n = n
        self._tables: tuple | None = None
        (self._p0,) = frozen((self._x0, self._y0))

    @property
    def params(self) -> tuple[float, float, float, float, float, float]:
        """(x0 m, y0 m, heading rad, curvature 1/m, rate 1/m^2, length m): the defining floats."""
        return (self._x0, self._y0, self.theta0, self.k0, self.dk, self._L)

    def __repr__(self) -> str:
        return (f"Clothoid(start={[self._x0, self._y0]}, heading={self.theta0}, curvature={self.k0}, "
                f"rate={self.dk}, length={self._L})")

    def __reduce__(self):
        return (Clothoid, ((self._x0, self._y0), self.theta0, self.k0, self.dk, self._L))

    # -- the series -----------------------------------------------------------------------------------------
    def _panel_coefficients(self, k_a: float) -> list[complex]:
        """c_m = a_m / (m + 1), m < SERIES_TERMS: F(tau) = tau sum_m c_m tau^m on a panel of curvature k_a."""
        dk = self.dk
        a_prev, a = 0j, 1 + 0j
        out = [a]
        for m in range(SERIES_TERMS - 1):
            a_prev, a = a, 1j * (k_a * a + dk * a_prev) / (m + 1)
            out.append(a / (m + 2))
        return out

    def _theta(self, s: float) -> float:
        return self.theta0 + s * (self.k0 + 0.5 * self.dk * s)

    @property
    def _tab(self) -> tuple:
        """(panel coefficient rows (n, M) complex, panel start points (n,) complex, e^{i theta(s_a)} (n,))."""
        if self._tables is None:
            h, n = self._h, self._n
            rows = [self._panel_coefficients(self.k0 + self.dk * (a * h)) for a in range(n)]
            rot = [cmath.exp(1j * self._theta(a * h)) for a in range(n)]
            z = [complex(self._x0, self._y0)]
            for a in range(n - 1):
                acc = 0j
                for c in reversed(rows[a]):
                    acc = acc * h + c
                z.append(z[-1] + rot[a] * (acc * h))
            self._tables = (np.array(rows), np.array(z), np.array(rot), rows, z, rot)
        return self._tables

    def _zs(self, s: float) -> complex:
        """z(s) for one s in [0, L] (pure Python: the distance search evaluates a few points at a time)."""
        tab = self._tab
        a = min(int(s / self._h), self._n - 1)
        tau = s - a * self._h
        acc = 0j
        for c in reversed(tab[3][a]):
            acc = acc * tau + c
        return tab[4][a] + tab[5][a] * (acc * tau)

    # -- Piece interface ------------------------------------------------------------------------------------
    @property
    def length(self) -> float:
        return self._L

    def point_at(self, s) -> np.ndarray:
        s = np.clip(np.atleast_1d(np.asarray(s, dtype=float)), 0.0, self._L)
        C, Z, R = self._tab[:3]
        a = np.minimum((s / self._h).astype(int), self._n - 1)
        tau = s - a * self._h
        rows = C[a]
        acc = rows[:, -1].copy()
        for m in range(SERIES_TERMS - 2, -1, -1):
            acc = acc * tau + rows[:, m]
        z = Z[a] + R[a] * (acc * tau)
        return np.column_stack([z.real, z.imag])

    def heading_at(self, s) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, dtype=float))
        return wrap_angle(self.theta0 + s * (self.k0 + 0.5 * self.dk * s))

    def curvature_at(self, s) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, dtype=float))
        return self.k0 + self.dk * s

    @property
    def start(self) -> np.ndarray:
        return self._p0.copy()

    @property
    def start_heading(self) -> float:
        return float(wrap_angle(self.theta0))

    @property
    def end_heading(self) -> float:
        return float(wrap_angle(self._theta(self._L)))

    @property
    def start_curvature(self) -> float:
        return self.k0

    @property
    def end_curvature(self) -> float:
        return self.k1

    def max_abs_curvature(self) -> float:
        """max |kappa| (1/m): at an end, since kappa is linear in s."""
        return max(abs(self.k0), abs(self.k1))

    def max_abs_curvature_rate(self) -> float:
        """|dkappa/ds| = |dk| (1/m^2), constant."""
        return abs(self.dk)

    def curvature_excess_length(self, kappa: float) -> float:
        """Exact arc length (m) over which |kappa(s)| > ``kappa`` (1/m, >= 0): kappa(s) is linear, so the two
        sets {kappa > k} and {kappa < -k} are intervals with closed-form ends."""
        k = _finite(kappa, "curvature limit (1/m)")
        if k < 0.0:
            raise GeometryError(f"curvature limit must be >= 0 (1/m), got {kappa!r}")
        L, k0, dk = self._L, self.k0, self.dk
        if dk == 0.0:
            return L if abs(k0) > k else 0.0
        total = 0.0
        for level, above in ((k, True), (-k, False)):
            cut = (level - k0) / dk  # where kappa(s) = level
            # kappa > level for s > cut when dk > 0 (kappa < level likewise for s < cut)
            upper_side = (dk > 0.0) == above
            lo, hi = (max(cut, 0.0), L) if upper_side else (0.0, min(cut, L))
            total += max(hi - lo, 0.0)
        return total

    # -- distance -------------------------------------------------------------------------------------------
    def project(self, p) -> tuple[float, float]:
        return self.project_window(p, 0.0, self._L)

    def project_window(self, p, s_lo: float, s_hi: float) -> tuple[float, float]:
        """Closest point to p over s in [s_lo, s_hi]: (s, distance) in metres, by the branch and bound of
        the module docstring (every surviving interval within ``DIST_TOL`` of the result, so the distance is
        the exact minimum to that tolerance; where more than ``_MAX_LIVE`` intervals stay alive, p is near a
        centre of curvature and the distance is flat: the result is then within kb w^2 / 2 of the minimum, w
        the last half-width, about 1e-7 m for a 3 m arc of curvature 1/m)."""
        P = complex(float(p[0]), float(p[1]))
        lo = min(max(float(s_lo), 0.0), self._L)
        hi = min(max(float(s_hi), lo), self._L)
        best_s, best_d = lo, abs(self._zs(lo) - P)
        d_hi = abs(self._zs(hi) - P)
        if d_hi < best_d:
            best_s, best_d = hi, d_hi
        if hi <= lo:
            return best_s, best_d
        live = [(lo, hi)]
        for _ in range(_MAX_LEVELS):
            nxt = []
            for a, b in live:
                res = self._interval(P, a, b, best_d)
                if res is None:
                    continue
                s_c, d_c, lb, solved = res
                if d_c < best_d:
                    best_s, best_d = s_c, d_c
                if not solved and lb < best_d - DIST_TOL:
                    m = 0.5 * (a + b)
                    nxt += [(a, m), (m, b)]
            # drop survivors that the improved best now excludes (their bound was computed before it)
            live = nxt
            if not live or len(live) > _MAX_LIVE:
                break
        return best_s, best_d

    def _interval(self, P: complex, a: float, b: float, best: float):
        """(s, distance of a candidate, lower bound on the interval, solved) for [a, b], or None when the
        interval is excluded outright."""
        m = 0.5 * (a + b)
        w = 0.5 * (b - a)
        zm = self._zs(m)
        v = P - zm
        dm = abs(v)
        if dm - w >= best:
            return None
        T = cmath.exp(1j * self._theta(m))
        t = v.real * T.real + v.imag * T.imag
        t = -w if t < -w else (w if t > w else t)
        kb = max(abs(self.k0 + self.dk * a), abs(self.k0 + self.dk * b))
        lb = max(abs(v - t * T) - 0.5 * kb * w * w, dm - w)
        if lb >= best:
            return None
        # f = (z - p) . T has f' = 1 + kappa g, g = (z - p) . N, and g' = -kappa f, so on [a, b] g lies within
        # delta = kb (dm + w) w of g(m) and kappa between its end values: f' > 0 when every corner product is
        # above -1 (then one minimum, found directly)
        g = v.real * T.imag - v.imag * T.real  # (z(m) - p) . N(m), N = i T
        delta = kb * (dm + w) * w
        ka, kc = self.k0 + self.dk * a, self.k0 + self.dk * b
        if min(ka * (g - delta), ka * (g + delta), kc * (g - delta), kc * (g + delta)) > -1.0:
            s_c, d_c = self._monotone_min(P, a, b)
            return s_c, d_c, d_c, True
        return m, dm, lb, False

    def _f(self, P: complex, s: float) -> tuple[float, float, complex]:
        """f(s) = (z - p) . T, its derivative 1 + kappa (z - p) . N, and z(s)."""
        z = self._zs(s)
        T = cmath.exp(1j * self._theta(s))
        r = z - P
        f = r.real * T.real + r.imag * T.imag
        fn = r.imag * T.real - r.real * T.imag  # (z - p) . N, N = i T
        return f, 1.0 + (self.k0 + self.dk * s) * fn, z

    def _monotone_min(self, P: complex, a: float, b: float) -> tuple[float, float]:
        """Minimum distance on [a, b] where f is increasing: an end when f does not change sign, else the
        root of f by Newton steps kept inside the shrinking sign bracket (bisection when a step leaves it)."""
        fa, _, za = self._f(P, a)
        if fa >= 0.0:
            return a, abs(za - P)
        fb, _, zb = self._f(P, b)
        if fb <= 0.0:
            return b, abs(zb - P)
        s = 0.5 * (a + b)
        for _ in range(100):
            f, df, _ = self._f(P, s)
            if f < 0.0:
                a = s
            else:
                b = s
            step = s - f / df if df > 0.0 else 0.5 * (a + b)
            s_new = step if a < step < b else 0.5 * (a + b)
            if s_new == s or b - a <= 4e-16 * max(1.0, abs(s)):
                break
            s = s_new
        return s, abs(self._zs(s) - P)
