"""The certificate of ``convex-bspline``: the per-span orientation of its constraints, the curvature bound and
clearance margin its solution provably keeps, their re-centring on a solution, and the rigorous piece-by-piece
check of an assembled path (the argument is in the module docstring of ``methods.spline.convex``).

Units: metres, radians, 1/m; world frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import Bezier, Path, clamped_knots, derivative_control_points
from .common import CLEARANCE_TOL, KAPPA_RTOL, unit
from .guide import guide_from_spline

__all__ = ["SpanParameters", "bezier_curvature_bound", "bezier_curvature_bounds", "certificate_bound", "certified",
           "clearance_margin", "refined", "span_parameters", "verify_path"]


@dataclass
class SpanParameters:
    """Per-span choices orienting the convex constraints (metres, unscaled): unit tangents t (ns, 2),
    speeds v (ns,) in m per unit u, and per obstacle unit normals (n_obs, ns, 2) and offsets (n_obs, ns) of
    the half-planes a . x >= b."""

    tdir: np.ndarray
    vmin: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray


def span_parameters(points: np.ndarray, tangents: np.ndarray, n_spans: int, obstacles, speed: float,
                    alpha: float) -> SpanParameters:
    """Constraint orientation from a guide curve sampled at ``n_spans * m + 1`` points evenly in u
    (``points``, unit ``tangents``): t_j = mean tangent over span j, v_j = alpha * speed, and for each
    obstacle the normal = mean unit direction from its centre to the span's points (the direction of the
    nearest point when the mean degenerates), offset a . c + R."""
    m = (len(points) - 1) // n_spans
    idx = np.arange(n_spans)[:, None] * m + np.arange(m + 1)[None, :]
    pts, tan = points[idx], tangents[idx]  # (ns, m+1, 2)
    tdir = unit(tan.mean(axis=1))
    normals = np.zeros((len(obstacles), n_spans, 2))
    offsets = np.zeros((len(obstacles), n_spans))
    for o, ob in enumerate(obstacles):
        c = np.asarray(ob.center, dtype=float)
        rel = pts - c
        d = np.linalg.norm(rel, axis=-1)
        mean = (rel / np.where(d > 0, d, 1.0)[..., None]).mean(axis=1)
        near = rel[np.arange(n_spans), np.argmin(d, axis=1)]
        weak = np.linalg.norm(mean, axis=1) < 0.2
        a = np.where(weak[:, None], near, mean)
        a = unit(a)
        a[np.linalg.norm(a, axis=1) == 0] = np.array([0.0, 1.0])
        normals[o] = a
        offsets[o] = a @ c + ob.safety_radius
    return SpanParameters(tdir, np.full(n_spans, alpha * speed), normals, offsets)


def certificate_bound(ctrl: np.ndarray, degree: int, tdir: np.ndarray) -> np.ndarray:
    """Per span j, the certified curvature bound max_k ||S_k|| / (min_k Q_k . t_j)^2 (1/m) of the control
    points ``ctrl`` (m) with directions ``tdir``; inf where some Q_k . t_j <= 0."""
    n = len(ctrl)
    knots = clamped_knots(n, degree)
    Q, k1 = derivative_control_points(knots, degree, ctrl)
    S, _ = derivative_control_points(k1, degree - 1, Q)
    ns = n - degree
    # speed_j = min_{i<p} Q_{j+i} . t_j; acc_j = max_{i<p-1} ||S_{j+i}||
    speed = np.min(np.stack([np.einsum("ij,ij->i", Q[i:i + ns], tdir) for i in range(degree)]), axis=0)
    sn = np.hypot(S[:, 0], S[:, 1])
    acc = np.max(np.stack([sn[i:i + ns] for i in range(degree - 1)]), axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(speed > 0, acc / np.where(speed > 0, speed, 1.0) ** 2, np.inf)


def clearance_margin(ctrl: np.ndarray, degree: int, params: SpanParameters) -> float:
    """min over (span, obstacle) of a . P_k - b over the span's control points (m); >= 0 certifies."""
    if params.normals.shape[0] == 0:
        return math.inf
    ns = len(ctrl) - degree
    worst = math.inf
    for o in range(params.normals.shape[0]):
        for i in range(degree + 1):
            worst = min(worst, float(np.min(np.einsum("ij,ij->i", params.normals[o], ctrl[i:i + ns])
                                            - params.offsets[o])))
    return worst


def certified(ctrl: np.ndarray, degree: int, params: SpanParameters, kappa_max: float) -> tuple[bool, float, float]:
    kb = float(np.max(certificate_bound(ctrl, degree, params.tdir)))
    cm = clearance_margin(ctrl, degree, params)
    return (kb <= kappa_max and cm >= 0.0), kb, cm


def refined(ctrl: np.ndarray, degree: int, old: SpanParameters, obstacles, kappa_max: float) -> SpanParameters:
    """Directions, speeds and half-planes re-centred on the solution ``ctrl``, span by span, kept only where
    ``ctrl`` satisfies them (so the previous solution stays feasible and the objective cannot increase)."""
    n = len(ctrl)
    ns = n - degree
    pts, tan = guide_from_spline(ctrl, degree, ns)
    new = span_parameters(pts, tan, ns, obstacles, 1.0, 0.0)
    knots = clamped_knots(n, degree)
    Q, _ = derivative_control_points(knots, degree, ctrl)
    tdir, vmin = old.tdir.copy(), old.vmin.copy()
    for j in range(ns):
        v_new = 0.999 * float(np.min(Q[j:j + degree] @ new.tdir[j]))  # 0.999: room for the tightening
        if v_new >= old.vmin[j]:  # keeps Q . t >= v and ||S|| <= kappa_max v^2 for the old solution
            tdir[j], vmin[j] = new.tdir[j], v_new
    normals, offsets = old.normals.copy(), old.offsets.copy()
    for o in range(len(obstacles)):
        for j in range(ns):
            a, b = new.normals[o, j], new.offsets[o, j]
            if np.min(ctrl[j:j + degree + 1] @ a) - b >= 0.0:
                normals[o, j], offsets[o, j] = a, b
    return SpanParameters(tdir, vmin, normals, offsets)


def bezier_curvature_bounds(P: np.ndarray) -> np.ndarray:
    """Upper bounds (1/m) on |curvature| over Bézier pieces from their own control points P (m, deg+1, 2):
    with D1, D2 the control points of B' and B'' and t the unit mean of D1,
    kappa <= max ||D2|| / (min D1 . t)^2 (the argument of the module docstring applied to the piece);
    inf where some D1 . t <= 0."""
    deg = P.shape[1] - 1
    if deg < 2:
        return np.zeros(len(P))
    D1 = deg * np.diff(P, axis=1)
    D2 = (deg - 1) * np.diff(D1, axis=1)
    t = unit(D1.mean(axis=1))
    v = np.min(np.einsum("mkj,mj->mk", D1, t), axis=1)
    a = np.max(np.hypot(D2[..., 0], D2[..., 1]), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(v > 0, a / np.where(v > 0, v, 1.0) ** 2, np.inf)


def bezier_curvature_bound(piece: Bezier) -> float:
    """``bezier_curvature_bounds`` of one piece (1/m)."""
    return float(bezier_curvature_bounds(piece.P[None])[0])


def verify_path(path: Path, obstacles, kappa_max: float,
                normals: dict[int, np.ndarray] | None = None) -> tuple[bool, float, float]:
    """Rigorous check of the exact path, piece by piece: curvature <= kappa_max (1 + ``KAPPA_RTOL``) and
    clearance >= -``CLEARANCE_TOL`` (m). A Bézier piece passes on ``bezier_curvature_bounds`` when that bound
    holds, otherwise on its exact maximum (``max_abs_curvature``); lines and arcs on their exact curvature.
    Clearance of a Bézier piece from obstacle o (centre c, safety radius R), first proof that holds: (1) a half-plane
    a . (x - c) >= R holding all its control points, for a unit normal a among ``normals[o]`` (k, 2)
    (candidates, e.g. the convex program's half-plane normals; any unit vector is a valid candidate, the
    check is what proves it) and the direction from c to the nearest control point; the half-plane excludes
    the disc and holds the curve's convex hull; (2) the disc holding its control points is outside the
    circle; (3) its exact distance (``min_distance``). Lines and arcs on their exact distance. Returns (ok,
    an upper bound on the max curvature, a lower bound on the clearance); both are exact values where the
    exact computation was needed."""
    k_lim = kappa_max * (1 + KAPPA_RTOL)
    kmax, clear = 0.0, math.inf
    groups: dict[int, list] = {}
    for piece in path.pieces:
        if isinstance(piece, Bezier):
            groups.setdefault(piece.degree, []).append(piece)
        else:
            kmax = max(kmax, piece.max_abs_curvature())
            for ob in obstacles:
                clear = min(clear, piece.min_distance(ob.center) - ob.safety_radius)
    for pieces in groups.values():
        P = np.stack([pc.P for pc in pieces])
        kb = bezier_curvature_bounds(P)
        for i in np.nonzero(kb > k_lim)[0]:
            kb[i] = pieces[i].max_abs_curvature()
        kmax = max(kmax, float(np.max(kb)))
        cen = P.mean(axis=1)
        rad = np.max(np.hypot(*(P - cen[:, None, :]).transpose(2, 0, 1)), axis=1)
        for o, ob in enumerate(obstacles):
            R = ob.safety_radius
            c = np.asarray(ob.center, dtype=float)
            rel = P - c  # (m, deg+1, 2)
            dist = np.hypot(rel[..., 0], rel[..., 1])
            near = rel[np.arange(len(P)), np.argmin(dist, axis=1)]
            cand = [unit(near)[:, None, :]]  # (m, 1, 2)
            if normals is not None and o in normals and len(normals[o]):
                cand.append(np.broadcast_to(unit(np.asarray(normals[o], float))[None], (len(P), len(normals[o]), 2)))
            A = np.concatenate(cand, axis=1)  # (m, k, 2) candidate unit normals per piece
            # half-plane margin per (piece, candidate): min over control points of a . (P - c) - R
            hp = np.min(np.einsum("mkc,mjc->mkj", A, rel), axis=2).max(axis=1) - R
            lb = np.maximum(hp, np.hypot(*(cen - c).T) - rad - R)
            for i in np.nonzero(lb < -CLEARANCE_TOL)[0]:
                lb[i] = pieces[i].min_distance(ob.center) - R
            clear = min(clear, float(np.min(lb)))
    return (kmax <= k_lim and clear >= -CLEARANCE_TOL), kmax, clear
