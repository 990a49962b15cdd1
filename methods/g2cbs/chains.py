"""The inner boundary ("chain") of a G2CBS corner, tabulated for the closed-form detour design, and the
length a corner saves over its polyline.

Frame and units: metres, radians CCW from +x; tabulated quantities are per metre of d (eq. 19).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np

from ..geometry import CubicBezier
from .corners import corner_spirals
from .equations import C2Choice, constants, min_corner_d

__all__ = ["ChainTable", "TableView", "chain_table", "corner_chain", "save", "save_scalar", "spiral_length_ratio"]


#: parameters at which each spiral is sampled for the chain (2**_CHAIN_DEPTH sub-arcs per spiral)
_CHAIN_DEPTH = 2
_CHAIN_T = np.linspace(0.0, 1.0, 2**_CHAIN_DEPTH + 1)


def _cubic_points(P: np.ndarray, t: np.ndarray) -> np.ndarray:
    s = 1.0 - t
    b = np.stack([s**3, 3 * s * s * t, 3 * s * t * t, t**3], axis=1)
    return b @ P


def corner_chain(theta: float, c2: C2Choice = "exact") -> np.ndarray:
    """Vertices (2m+1, 2) of the inscribed polygon of the G2CBS corner that turns right (clockwise) from
    heading ``theta`` (rad, in (0, pi)) to heading 0, corner at the origin, d = 1 m.

    The vertices are curve points at t = 0, 1/m, ..., 1 on each spiral (m = 4). Each spiral turns by less
    than pi/2 with curvature of one sign, so every sub-arc lies on the corner's side of its chord: the chain
    is a rigorous inner boundary (the curve never crosses to the obstacle's side of it), and it is convex.
    Everything scales with d: a corner with distance d has vertices d times these.
    """
    w1 = np.array((-math.cos(theta), -math.sin(theta)))
    B, E = corner_spirals(w1, (0.0, 0.0), (1.0, 0.0), 1.0, c2, d=1.0)
    first = _cubic_points(B, _CHAIN_T)
    second = _cubic_points(E[::-1], _CHAIN_T)
    if np.allclose(first[-1], second[0], rtol=0.0, atol=1e-12):
        second = second[1:]
    return np.concatenate([first, second])


@dataclass(frozen=True)
class ChainTable:
    """Tabulated chains on a grid of climb angles theta (rad): per theta, the unit-d distance dk = d kappa
    (eq. 19 times kappa_max), and for each chain edge its direction beta (rad) and offset o = n . V_start
    (m per m of d) with n = (-sin beta, cos beta) the edge's outward normal; s = 2 - (curve length / d),
    the length the corner saves over its polyline, per m of d.

    Immutable (read-only arrays). ``at(kappa_max, i0)`` gives the columns the detour design reads at one
    kappa_max from the i0-th angle on; the table keeps them (a plan revisits a few (kappa_max, i0))."""

    theta: np.ndarray
    dk: np.ndarray
    beta: np.ndarray  # (N, ne)
    off: np.ndarray  # (N, ne)
    save: np.ndarray  # (N,)
    # derived, for the closed-form design
    cot: np.ndarray  # (N,) cot(theta)
    sin: np.ndarray
    cos: np.ndarray
    cot_beta: np.ndarray  # (N, ne)
    inv_sin_beta: np.ndarray  # (N, ne)
    pos_den: np.ndarray  # (N, ne) cot(beta) - cot(theta) > 1e-12
    inv_den: np.ndarray  # (N, ne) 1 / (cot(beta) - cot(theta)) where positive, else 0
    cot_sum32: np.ndarray  # (N, N) cot(theta_i) + cot(theta_j), float32 (for ranking)
    ht_sum32: np.ndarray  # (N, N) tan(theta_i / 2) + tan(theta_j / 2), float32
    _views: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @cached_property
    def all_pos(self) -> bool:
        """Every chord is flatter than its climb line (cot(beta) - cot(theta) > 1e-12)."""
        return bool(self.pos_den.all())

    @cached_property
    def dk45(self) -> float:
        """d kappa at theta = 45 degrees, interpolated in the table."""
        return float(np.interp(math.pi / 4, self.theta, self.dk))

    @cached_property
    def edge_first(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ne, N) copies of 1/sin(beta), cot(beta) and inv_den (the edge axis first, so that a max over
        the edges is a reduction over the outer axis)."""
        return (np.ascontiguousarray(self.inv_sin_beta.T), np.ascontiguousarray(self.cot_beta.T),
                np.ascontiguousarray(self.inv_den.T))

    @cached_property
    def theta_list(self) -> list[float]:
        return self.theta.tolist()

    def tail(self, i0: int) -> ChainTable:
        """The table from the i0-th angle on (views, no copies)."""
        kw = {}
        for name, f in self.__dataclass_fields__.items():
            if f.init:
                a = getattr(self, name)
                kw[name] = a[i0:, i0:] if name in ("cot_sum32", "ht_sum32") else a[i0:]
        return ChainTable(**kw)

    def at(self, kappa_max: float, i0: int = 0) -> TableView:
        """The columns of the detour design at ``kappa_max`` (1/m) from the i0-th angle on."""
        key = (kappa_max, i0)
        v = self._views.get(key)
        if v is None:
            if len(self._views) > 512:
                self._views.clear()
            v = self._views[key] = self._view(kappa_max, i0)
        return v

    def _view(self, kappa_max: float, i0: int) -> TableView:
        full = self._views.get((kappa_max, 0)) if i0 > 0 else None
        if i0 > 0 and full is None:
            full = self.at(kappa_max, 0)
        if full is None:  # the whole table
            d = self.dk / kappa_max
            ds = d * self.save
            isbT, cbT, idT = self.edge_first
            return TableView(self, d, ds, -2.0 * ds, (2.0 * d) * self.sin,
                             np.ascontiguousarray((d[:, None] * self.off).T), isbT, cbT, idT, self.theta_list,
                             self.cot.tolist(), d.tolist(), -self.cot)
        f = full
        t = self.tail(i0)
        return TableView(t, f.d[i0:], f.ds[i0:], f.mds2[i0:], f.need_sin[i0:], f.doffT[:, i0:], f.isbT[:, i0:],
                         f.cbT[:, i0:], f.idT[:, i0:], f.theta[i0:], f.cot[i0:], f.d_list[i0:], -t.cot)


@dataclass(frozen=True)
class TableView:
    """A chain table at one kappa_max (1/m) from one angle on, as the detour design reads it: ``tab`` (the
    table's tail), d (m) per angle, d s, -2 d s, 2 d sin(theta), d off transposed (ne, N), 1/sin(beta),
    cot(beta) and inv_den transposed (ne, N), and as lists theta (rad), cot(theta), d (m); neg_cot =
    -cot(theta) (an exact negation)."""

    tab: ChainTable
    d: np.ndarray
    ds: np.ndarray
    mds2: np.ndarray
    need_sin: np.ndarray
    doffT: np.ndarray
    isbT: np.ndarray
    cbT: np.ndarray
    idT: np.ndarray
    theta: list
    cot: list
    d_list: list
    neg_cot: np.ndarray


def spiral_length_ratio(gamma: float, c2: C2Choice = "exact") -> float:
    """Length (m) of a G2CBS corner of deflection gamma (rad) with d = 1 m (both spirals)."""
    w1 = np.array((-math.cos(gamma), -math.sin(gamma)))
    B, E = corner_spirals(w1, (0.0, 0.0), (1.0, 0.0), 1.0, c2, d=1.0)
    return CubicBezier(B).length + CubicBezier(E[::-1]).length


@lru_cache(maxsize=4)
def chain_table(c2: C2Choice = "exact", n: int = 48, theta_min_deg: float = 1.0) -> ChainTable:
    """The chain table on ``n`` climb angles, geometrically spaced from ``theta_min_deg`` to 90 degrees."""
    theta = np.deg2rad(np.geomspace(theta_min_deg, 90.0, n))
    dk = min_corner_d(theta, 1.0, constants(c2)[3])  # eq. (19) times kappa_max
    betas, offs, saves = [], [], []
    for th in theta:
        V = corner_chain(float(th), c2)
        e = np.diff(V, axis=0)
        beta = np.arctan2(e[:, 1], e[:, 0])
        n_ = np.stack([-np.sin(beta), np.cos(beta)], axis=1)
        betas.append(beta)
        offs.append(np.sum(n_ * V[:-1], axis=1))
        saves.append(2.0 - spiral_length_ratio(float(th), c2))
    ne = min(len(b) for b in betas)
    if any(len(b) != ne for b in betas):  # pragma: no cover - chains have a fixed vertex count per c2
        raise RuntimeError("chain vertex counts differ across theta")
    arr = [np.array(x) for x in (theta, dk, betas, offs, saves)]
    beta = arr[2]
    cot = 1.0 / np.tan(theta)
    cb = 1.0 / np.tan(beta)
    ht = np.tan(0.5 * theta)
    den = cb - cot[:, None]
    pos = den > 1e-12
    arr += [cot, np.sin(theta), np.cos(theta), cb, 1.0 / np.sin(beta), pos,
            np.where(pos, 1.0 / np.where(pos, den, 1.0), 0.0),
            (cot[:, None] + cot[None, :]).astype(np.float32), (ht[:, None] + ht[None, :]).astype(np.float32)]
    for a in arr:
        a.flags.writeable = False
    return ChainTable(*arr)


@lru_cache(maxsize=4)
def _save_table(c2: str) -> tuple[np.ndarray, np.ndarray]:
    """s(gamma) = 2 - (corner length / d) on a grid of deflections (rad), for length estimates only."""
    g = np.deg2rad(np.linspace(0.5, 178.0, 120))
    s = np.array([2.0 - spiral_length_ratio(float(x), c2) for x in g])
    g.flags.writeable = s.flags.writeable = False
    return g, s


def save(gamma, c2: str):
    """The length (m per m of d) a corner of deflection gamma (rad, float or array) saves over its two
    half-legs, interpolated in a table (0 below 0.5 degrees)."""
    g, s = _save_table(c2)
    return np.interp(gamma, g, s, left=0.0)


def save_scalar(gamma: float, c2: str) -> float:
    """``save`` of one deflection (rad), as a float."""
    g, sv = _save_table(c2)
    return float(np.interp(gamma, g, sv, left=0.0))
