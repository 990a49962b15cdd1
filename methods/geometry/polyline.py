"""Points against a polyline (a route): the one home of point-to-segment distances."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

__all__ = ["DIRECT_PAIRS", "segment_distances", "project_to_polyline", "first_crossing"]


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


#: project_to_polyline compares every point with every leg up to this many pairs; beyond, a spatial index
#: (the memory of the all-pairs arrays grows as points x legs: 320,000 x 10,000 would be 49 GiB)
DIRECT_PAIRS = 2_000_000
#: points per block of the indexed projection (bounds its candidate lists)
_BLOCK = 20_000


def project_to_polyline(waypoints, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest points of the polyline through ``waypoints`` to ``points`` (n, 2): arc-length stations (m)
    along the polyline, distances (m), and the index of the nearest leg (the first of equally near ones).

    Up to ``DIRECT_PAIRS`` point-leg pairs every pair is computed (``segment_distances``); beyond, the legs
    are found through a k-d tree of leg pieces (``_indexed_projection``: exact, memory linear in points +
    legs)."""
    W = np.asarray(waypoints, dtype=float)
    legs = np.hypot(*np.diff(W, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(legs)])
    P = np.atleast_2d(np.asarray(points, dtype=float))
    if P.shape[0] * (len(W) - 1) <= DIRECT_PAIRS:
        dist, t = segment_distances(P, W[:-1], W[1:])
        k = np.argmin(dist, axis=1)
        rows = np.arange(dist.shape[0])
        return cum[k] + t[rows, k] * legs[k], dist[rows, k], k
    k, t, d = _indexed_projection(W, legs, P)
    return cum[k] + t * legs[k], d, k


def _pair_distances(P: np.ndarray, A: np.ndarray, AB: np.ndarray, L2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distances (m) and foot parameters of paired points P[i] and segments (A[i], A[i] + AB[i]) (the
    arithmetic of ``segment_distances``, row by row)."""
    rel = P - A
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(L2 > 0, np.einsum("ij,ij->i", rel, AB) / np.where(L2 > 0, L2, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    q = A + t[:, None] * AB
    return np.hypot(*(P - q).T), t


def _indexed_projection(W: np.ndarray, legs: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, ...]:
    """(nearest leg, foot parameter, distance) of every point, exactly, through a k-d tree.

    Every leg is cut into pieces of length <= ell (ell: the median leg, at least total / (8 legs), so at
    most 9 x legs pieces) whose midpoints m_p go into the tree; a piece's points lie within h (its half
    length) of m_p. First the legs of the K nearest midpoints are compared exactly; the answer d is proven
    when the K-th midpoint is farther than d + h_max (no other piece can be nearer). The points left in
    doubt take the legs of every piece with |q - m_p| <= u + h_max, u the distance to the nearest vertex or
    midpoint (an upper bound on the answer): those are the only candidates."""
    from scipy.spatial import cKDTree

    A, AB = W[:-1], np.diff(W, axis=0)
    L2 = np.einsum("ij,ij->i", AB, AB)
    total = float(legs.sum())
    ell = max(float(np.median(legs)), total / (8.0 * len(legs)), 1e-300)
    n_piece = np.maximum(np.ceil(legs / ell).astype(np.int64), 1)
    owner = np.repeat(np.arange(len(legs)), n_piece)
    first = np.cumsum(n_piece) - n_piece
    frac = (np.arange(len(owner)) - first[owner] + 0.5) / n_piece[owner]
    mids = A[owner] + frac[:, None] * AB[owner]
    half = 0.5 * float(np.max(legs[owner] / n_piece[owner])) * (1.0 + 1e-9)
    k_out = np.empty(len(P), dtype=np.int64)
    t_out, d_out = np.empty(len(P)), np.empty(len(P))
    # pass 1, by blocks of points: the legs of the K nearest midpoints
    K = min(8, len(owner))
    mid_tree = cKDTree(mids)
    doubts = []
    for b0 in range(0, len(P), _BLOCK):
        rows = np.arange(b0, min(b0 + _BLOCK, len(P)))
        dk, ik = mid_tree.query(P[rows], k=K)
        dk, ik = dk.reshape(len(rows), K), ik.reshape(len(rows), K)
        _best(P, A, AB, L2, np.repeat(rows, K), owner[ik.ravel()], k_out, t_out, d_out)
        if K < len(owner):
            doubts.append(rows[~(dk[:, -1] - half > d_out[rows] * (1.0 + 1e-9))])
    doubt = np.concatenate(doubts) if doubts else np.zeros(0, dtype=np.int64)
    if len(doubt):  # pass 2: every piece in the ball of the points in doubt (and the legs of vertices)
        tree = cKDTree(np.vstack([mids, W]))
        for b0 in range(0, len(doubt), _BLOCK):
            rows = doubt[b0:b0 + _BLOCK]
            Q = P[rows]
            u, _ = tree.query(Q)
            balls = tree.query_ball_point(Q, u * (1.0 + 1e-9) + half + 1e-12)
            counts = np.fromiter((len(b) for b in balls), dtype=np.int64, count=len(Q))
            hits = np.fromiter((h for b in balls for h in b), dtype=np.int64, count=int(counts.sum()))
            r = np.repeat(rows, counts)
            vert = hits >= len(owner)
            v = hits[vert] - len(owner)  # vertex W_v belongs to legs v - 1 and v
            leg_of = np.concatenate([owner[hits[~vert]], np.minimum(v, len(legs) - 1), np.maximum(v - 1, 0)])
            r = np.concatenate([r[~vert], r[vert], r[vert]])
            _best(P, A, AB, L2, r, leg_of, k_out, t_out, d_out)
    return k_out, t_out, d_out


def _best(P, A, AB, L2, row: np.ndarray, leg: np.ndarray, k_out, t_out, d_out) -> None:
    """For the candidate pairs (point ``row``, ``leg``): each point's nearest candidate leg (the lowest index
    among equally near ones, as the all-pairs argmin), written into the outputs at its row."""
    d, t = _pair_distances(P[row], A[leg], AB[leg], L2[leg])
    order = np.lexsort((leg, d, row))
    starts = np.concatenate([[0], np.nonzero(np.diff(row[order]))[0] + 1])
    sel = order[starts]
    rr = row[sel]
    k_out[rr], t_out[rr], d_out[rr] = leg[sel], t[sel], d[sel]


#: first_crossing compares every pair of legs up to this many legs; beyond, only the pairs whose boxes
#: overlap in x (a sweep over the legs sorted by their left end)
SWEEP_LEGS = 64


def first_crossing(waypoints) -> tuple[int, int] | None:
    """The first pair of non-adjacent legs (i, j), i < j, of the polyline that cross or touch, else None.

    Proper crossings and touching (an end point on the other segment, to 1e-12 of the coordinates' scale)
    both count; consecutive legs share a waypoint and are not compared. Plain floats with a bounding-box
    test first: planners call this on every candidate polyline (a few dozen legs at most); above
    ``SWEEP_LEGS`` legs the candidate pairs come from a sweep in x (the same pairs that pass the box test,
    so the same answer, in time about linear in the legs for a survey route)."""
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
    if n > SWEEP_LEGS:  # the least touching pair of each block of candidates; the least of those
        best: tuple[int, int] | None = None
        for block in _box_pairs(legs):
            for pair in block:
                if best is not None and pair >= best:
                    break
                if _touch(legs[pair[0]], legs[pair[1]], area_tol):
                    best = pair
                    break
        return best
    for i in range(n - 2):
        xlo, xhi, ylo, yhi = legs[i][4:]
        for j in range(i + 2, n):
            pxl, pxh, pyl, pyh = legs[j][4:]
            if xhi < pxl or pxh < xlo or yhi < pyl or pyh < ylo:
                continue
            if _touch(legs[i], legs[j], area_tol):
                return i, j
    return None


def _touch(li: tuple, lj: tuple, area_tol: float) -> bool:
    """Legs (with their grown boxes, as in ``first_crossing``) that cross properly or touch."""
    ax, ay, bx, by, xlo, xhi, ylo, yhi = li
    cx, cy, dx, dy, pxl, pxh, pyl, pyh = lj
    ex, ey = bx - ax, by - ay
    fx, fy = dx - cx, dy - cy
    o1 = ex * (cy - ay) - ey * (cx - ax)  # orientation of c, d about a -> b; of a, b about c -> d
    o2 = ex * (dy - ay) - ey * (dx - ax)
    o3 = fx * (ay - cy) - fy * (ax - cx)
    o4 = fx * (by - cy) - fy * (bx - cx)
    if ((o1 > area_tol and o2 < -area_tol) or (o1 < -area_tol and o2 > area_tol)) and \
            ((o3 > area_tol and o4 < -area_tol) or (o3 < -area_tol and o4 > area_tol)):
        return True
    return ((abs(o1) <= area_tol and xlo <= cx <= xhi and ylo <= cy <= yhi) or
            (abs(o2) <= area_tol and xlo <= dx <= xhi and ylo <= dy <= yhi) or
            (abs(o3) <= area_tol and pxl <= ax <= pxh and pyl <= ay <= pyh) or
            (abs(o4) <= area_tol and pxl <= bx <= pxh and pyl <= by <= pyh))


#: candidate pairs per block of the sweep (bounds its memory on routes whose legs overlap a lot)
_PAIR_BLOCK = 500_000


def _box_pairs(legs: list[tuple]) -> Iterator[list[tuple[int, int]]]:
    """Blocks of the pairs (i, j), j >= i + 2, whose grown boxes overlap, each block in lexicographic order:
    legs sorted by their box's left end; each leg meets those after it whose left end is within its box in
    x, then y. A block holds the pairs of consecutive sorted legs, up to about ``_PAIR_BLOCK`` of them."""
    B = np.array([leg[4:] for leg in legs])  # xlo, xhi, ylo, yhi
    order = np.argsort(B[:, 0], kind="stable")
    Bs = B[order]
    stop = np.searchsorted(Bs[:, 0], Bs[:, 1], side="right")  # sorted positions r + 1 .. stop - 1 overlap in x
    count = np.maximum(stop - np.arange(len(Bs)) - 1, 0)
    ends = np.cumsum(count)
    r0 = 0
    while r0 < len(Bs):
        base = ends[r0] - count[r0]
        r1 = max(int(np.searchsorted(ends, base + _PAIR_BLOCK, side="right")), r0 + 1)
        c = count[r0:r1]
        r = np.repeat(np.arange(r0, r1), c)
        q = r + 1 + (np.arange(int(c.sum())) - np.repeat(np.cumsum(c) - c, c))
        ok = (Bs[q, 2] <= Bs[r, 3]) & (Bs[r, 2] <= Bs[q, 3])
        a, b = order[r[ok]], order[q[ok]]
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        sel = hi - lo >= 2
        lo, hi = lo[sel], hi[sel]
        idx = np.lexsort((hi, lo))
        yield list(zip(lo[idx].tolist(), hi[idx].tolist(), strict=True))
        r0 = r1
