"""Points against a polyline (a route): the one home of point-to-segment distances."""

from __future__ import annotations

import numpy as np

__all__ = ["segment_distances", "project_to_polyline"]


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
