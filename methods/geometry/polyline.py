"""Points against a polyline (a route): the one home of point-to-segment distances."""

from __future__ import annotations

import numpy as np

__all__ = ["segment_distances", "project_to_polyline", "first_crossing"]


def segment_distances(points, a, b) -> tuple[np.ndarray, np.ndarray]:
    """Distances (N, M) in metres from N points to M segments a[j]-b[j], and the foot parameters t (N, M)
    in [0, 1] along each segment. Zero-length segments give t = 0."""
    P = np.atleast_2d(np.asarray(points, dtype=float))
    a = np.atleast_2d(np.asarray(a, dtype=float))
    ab = np.atleast_2d(np.asarray(b, dtype=float)) - a
    L2 = np.einsum("ij,ij->i", ab, ab)
    rel = P[:, None, :] - a[None, :, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(L2 > 0, np.einsum("nmj,mj->nm", rel, ab) / np.where(L2 > 0, L2, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    q = a[None] + t[..., None] * ab[None]
    return np.hypot(*(P[:, None, :] - q).transpose(2, 0, 1)), t


def project_to_polyline(waypoints, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest points of the polyline through ``waypoints`` to ``points`` (n, 2): arc-length stations (m)
    along the polyline, distances (m), and the index of the nearest leg."""
    W = np.asarray(waypoints, dtype=float)
    dist, t = segment_distances(points, W[:-1], W[1:])
    k = np.argmin(dist, axis=1)
    legs = np.hypot(*np.diff(W, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(legs)])
    rows = np.arange(dist.shape[0])
    return cum[k] + t[rows, k] * legs[k], dist[rows, k], k


def first_crossing(waypoints) -> tuple[int, int] | None:
    """The first pair of non-adjacent legs (i, j), i < j, of the polyline that cross or touch, else None.

    Proper crossings and touching (an end point on the other segment, to 1e-12 of the coordinates' scale)
    both count; consecutive legs share a waypoint and are not compared. Plain floats with a bounding-box
    test first: planners call this on every candidate polyline (a few dozen legs at most)."""
    # (a list of (x, y) floats is used as it is: planners hold their polylines that way)
    P = waypoints if isinstance(waypoints, list) else np.asarray(waypoints, dtype=float).tolist()
    n = len(P) - 1
    if n < 3:
        return None
    scale = max(max(abs(x), abs(y)) for x, y in P) or 1.0
    tol = 1e-12 * scale
    area_tol = tol * scale
    # per leg: its end points and its bounding box grown by tol
    legs = [(ax, ay, bx, by, min(ax, bx) - tol, max(ax, bx) + tol, min(ay, by) - tol, max(ay, by) + tol)
            for (ax, ay), (bx, by) in zip(P, P[1:], strict=False)]
    for i in range(n - 2):
        ax, ay, bx, by, xlo, xhi, ylo, yhi = legs[i]
        ex, ey = bx - ax, by - ay
        for j in range(i + 2, n):
            cx, cy, dx, dy, pxl, pxh, pyl, pyh = legs[j]
            if xhi < pxl or pxh < xlo or yhi < pyl or pyh < ylo:
                continue
            fx, fy = dx - cx, dy - cy
            o1 = ex * (cy - ay) - ey * (cx - ax)  # orientation of c, d about a -> b; of a, b about c -> d
            o2 = ex * (dy - ay) - ey * (dx - ax)
            o3 = fx * (ay - cy) - fy * (ax - cx)
            o4 = fx * (by - cy) - fy * (bx - cx)
            if ((o1 > area_tol and o2 < -area_tol) or (o1 < -area_tol and o2 > area_tol)) and \
                    ((o3 > area_tol and o4 < -area_tol) or (o3 < -area_tol and o4 > area_tol)):
                return i, j
            if (abs(o1) <= area_tol and xlo <= cx <= xhi and ylo <= cy <= yhi) or \
                    (abs(o2) <= area_tol and xlo <= dx <= xhi and ylo <= dy <= yhi) or \
                    (abs(o3) <= area_tol and pxl <= ax <= pxh and pyl <= ay <= pyh) or \
                    (abs(o4) <= area_tol and pxl <= bx <= pxh and pyl <= by <= pyh):
                return i, j
    return None
