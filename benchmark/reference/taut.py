"""Euclidean lower bounds (no curvature limit): the taut string around circles and tours through discs.

* ``taut_one(a, b, circle)``: the shortest path from point a to point b outside one open disc (closed form:
  the straight segment when it misses the disc, else tangent - arc - tangent on the shorter side).
* ``taut_many(a, b, circles)``: the shortest path outside several pairwise disjoint discs, by Dijkstra on the
  tangent visibility graph (points and tangent points as nodes, free tangent segments and arcs along the
  circles as edges); for disjoint discs a shortest path is made of such segments and arcs, so the graph holds
  it. Discs that overlap another are dropped first (a relaxation, so the value stays a lower bound).
* ``tour_bound(a, b, discs)``: a lower bound on the length of any curve from a to b that meets every disc
  (W_i, r_i), in any order. For one order the curve is at least as long as the polygon a, q_1, ..., q_k, b
  through the points where it meets the discs, and for unit vectors v_0..v_k weak duality gives

      sum |q_{i+1} - q_i| >= v_k.b - v_0.a + sum_i [(v_{i-1} - v_i).W_i - r_i |v_{i-1} - v_i|]

  for every choice of q_i in the discs; the v_i are taken from a near-optimal polygon (found by cyclic
  coordinate descent), so the bound is valid whatever the descent reached. Orders are searched by
  depth-first branch and bound on the gaps max(0, |W_i - W_j| - r_i - r_j) (a prefix is bounded by its gaps
  plus a minimum spanning tree of the rest); the result is the minimum over every order (orders pruned by
  their gap bound, or left open when the search budget ends, enter with that gap bound).

Units: metres. Frame: the scenario's planar frame.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence

__all__ = ["taut_one", "taut_many", "disjoint_subset", "tour_bound"]

Point = tuple[float, float]


def taut_one(a: Point, b: Point, circle: tuple[float, float, float]) -> float:
    """Shortest length (m) from a to b outside the open disc ``circle`` = (cx, cy, R); +inf if a or b is
    inside it."""
    cx, cy, R = circle
    ax, ay = a[0] - cx, a[1] - cy
    bx, by = b[0] - cx, b[1] - cy
    da, db = math.hypot(ax, ay), math.hypot(bx, by)
    if da < R or db < R:
        return math.inf
    dx, dy = bx - ax, by - ay
    L = math.hypot(dx, dy)
    if L == 0.0:
        return 0.0
    t = -(ax * dx + ay * dy) / (L * L)
    t = min(max(t, 0.0), 1.0)
    if math.hypot(ax + t * dx, ay + t * dy) >= R:
        return L
    theta = math.atan2(abs(ax * by - ay * bx), ax * bx + ay * by)  # angle a-c-b in [0, pi]
    phi = theta - math.acos(min(R / da, 1.0)) - math.acos(min(R / db, 1.0))
    return math.sqrt(max(da * da - R * R, 0.0)) + math.sqrt(max(db * db - R * R, 0.0)) + R * max(phi, 0.0)


def disjoint_subset(circles: Sequence[tuple[float, float, float]]) -> list[tuple[float, float, float]]:
    """A subset of pairwise disjoint circles (greedy, largest first); dropping circles relaxes the problem."""
    keep: list[tuple[float, float, float]] = []
    for c in sorted(circles, key=lambda c: -c[2]):
        if all(math.hypot(c[0] - k[0], c[1] - k[1]) > c[2] + k[2] for k in keep):
            keep.append(c)
    return keep


def _seg_hits(p: Point, q: Point, c: tuple[float, float, float], slack: float) -> bool:
    """Whether the segment p-q enters the open disc c shrunk by ``slack`` (m)."""
    cx, cy, R = c
    dx, dy = q[0] - p[0], q[1] - p[1]
    L2 = dx * dx + dy * dy
    t = 0.0 if L2 == 0.0 else min(max(((cx - p[0]) * dx + (cy - p[1]) * dy) / L2, 0.0), 1.0)
    return math.hypot(p[0] + t * dx - cx, p[1] + t * dy - cy) < R - slack


def _point_tangents(p: Point, c: tuple[float, float, float]) -> list[float]:
    """Angles (rad, seen from c) of the tangent points of the two tangents from p to circle c."""
    cx, cy, R = c
    d = math.hypot(p[0] - cx, p[1] - cy)
    if d <= R:
        return []
    base = math.atan2(p[1] - cy, p[0] - cx)
    off = math.acos(R / d)
    return [base + off, base - off]


def _circle_tangents(c1, c2) -> list[tuple[float, float]]:
    """(angle on c1, angle on c2) of the four common tangents of two disjoint circles."""
    x1, y1, r1 = c1
    x2, y2, r2 = c2
    d = math.hypot(x2 - x1, y2 - y1)
    base = math.atan2(y2 - y1, x2 - x1)
    out = []
    if d > abs(r1 - r2):  # outer: both normals on the same side
        g = math.acos((r1 - r2) / d)
        out += [(base + g, base + g), (base - g, base - g)]
    if d > r1 + r2:  # inner: opposite normals
        g = math.acos((r1 + r2) / d)
        out += [(base + g, base + g + math.pi), (base - g, base - g + math.pi)]
    return out


def taut_many(a: Point, b: Point, circles: Sequence[tuple[float, float, float]]) -> float:
    """Shortest length (m) from a to b outside the open discs (a relaxation: only a disjoint subset is kept;
    +inf when a or b is inside a kept disc)."""
    cs = disjoint_subset(circles)
    if not cs:
        return math.hypot(b[0] - a[0], b[1] - a[1])
    if len(cs) == 1:
        return taut_one(a, b, cs[0])
    for cx, cy, R in cs:
        if math.hypot(a[0] - cx, a[1] - cy) < R or math.hypot(b[0] - cx, b[1] - cy) < R:
            return math.inf
    slack = 1e-9 * max(1.0, max(abs(v) for c in cs for v in c[:2]))
    nodes: list[Point] = [a, b]
    on_circle: dict[int, list[tuple[float, int]]] = {j: [] for j in range(len(cs))}
    edges: dict[int, list[tuple[int, float]]] = {0: [], 1: []}

    def add_node(j: int, ang: float) -> int:
        cx, cy, R = cs[j]
        nodes.append((cx + R * math.cos(ang), cy + R * math.sin(ang)))
        k = len(nodes) - 1
        edges[k] = []
        on_circle[j].append((ang % (2.0 * math.pi), k))  # in [0, 2 pi): consecutive gaps are >= 0
        return k

    def link(i: int, k: int, skip: tuple[int, ...]) -> None:
        p, q = nodes[i], nodes[k]
        if any(_seg_hits(p, q, c, slack) for j, c in enumerate(cs) if j not in skip):
            return
        w = math.hypot(q[0] - p[0], q[1] - p[1])
        edges[i].append((k, w))
        edges[k].append((i, w))

    link(0, 1, ())
    for j, c in enumerate(cs):
        for end in (0, 1):
            for ang in _point_tangents(nodes[end], c):
                link(end, add_node(j, ang), (j,))
        for i in range(j + 1, len(cs)):
            for a1, a2 in _circle_tangents(c, cs[i]):
                link(add_node(j, a1), add_node(i, a2), (j, i))
    for j, pts in on_circle.items():  # arcs between consecutive tangent points of a circle
        R = cs[j][2]
        pts.sort()
        for (g1, k1), (g2, k2) in zip(pts, pts[1:] + [(pts[0][0] + 2 * math.pi, pts[0][1])], strict=True):
            if len(pts) > 1:  # disjoint discs never cover a piece of another's boundary
                w = R * (g2 - g1)
                edges[k1].append((k2, w))
                edges[k2].append((k1, w))
    return _dijkstra(edges, 0, 1)


def _dijkstra(edges: dict[int, list[tuple[int, float]]], src: int, dst: int) -> float:
    dist = {src: 0.0}
    heap = [(0.0, src)]
    while heap:
        d, k = heapq.heappop(heap)
        if k == dst:
            return d
        if d > dist.get(k, math.inf):
            continue
        for n, w in edges[k]:
            nd = d + w
            if nd < dist.get(n, math.inf):
                dist[n] = nd
                heapq.heappush(heap, (nd, n))
    return math.inf


# -- tours through discs ------------------------------------------------------------------------------------
def _best_in_disc(p: Point, q: Point, w: Point, r: float) -> Point:
    """The point x of the disc (w, r) minimising |x - p| + |x - q| (golden section on the boundary angle
    when the segment p-q misses the disc; the segment's point nearest w otherwise)."""
    dx, dy = q[0] - p[0], q[1] - p[1]
    L2 = dx * dx + dy * dy
    t = 0.0 if L2 == 0.0 else min(max(((w[0] - p[0]) * dx + (w[1] - p[1]) * dy) / L2, 0.0), 1.0)
    fx, fy = p[0] + t * dx, p[1] + t * dy
    if math.hypot(fx - w[0], fy - w[1]) <= r:
        return fx, fy
    base = math.atan2(fy - w[1], fx - w[0])

    def f(g: float) -> float:
        x, y = w[0] + r * math.cos(g), w[1] + r * math.sin(g)
        return math.hypot(x - p[0], y - p[1]) + math.hypot(x - q[0], y - q[1])

    lo, hi = base - 0.5 * math.pi, base + 0.5 * math.pi
    g1, g2 = hi - 0.618033988749895 * (hi - lo), lo + 0.618033988749895 * (hi - lo)
    f1, f2 = f(g1), f(g2)
    for _ in range(24):  # 0.618^24 pi ~ 3e-5 rad: the dual bound stays valid whatever the accuracy
        if f1 < f2:
            hi, g2, f2 = g2, g1, f1
            g1 = hi - 0.618033988749895 * (hi - lo)
            f1 = f(g1)
        else:
            lo, g1, f1 = g1, g2, f2
            g2 = lo + 0.618033988749895 * (hi - lo)
            f2 = f(g2)
    g = 0.5 * (lo + hi)
    return w[0] + r * math.cos(g), w[1] + r * math.sin(g)


def _order_bound(a: Point, b: Point, discs: Sequence[tuple[float, float, float]], sweeps: int = 12) -> float:
    """A valid lower bound (m) on the polygon a, q_1..q_k, b with q_i in disc i (in this order), by weak
    duality from a near-optimal polygon (see the module docstring)."""
    q = [a] + [(d[0], d[1]) for d in discs] + [b]
    for _ in range(sweeps):
        moved = 0.0
        for i, (wx, wy, r) in enumerate(discs, start=1):
            new = _best_in_disc(q[i - 1], q[i + 1], (wx, wy), r)
            moved = max(moved, abs(new[0] - q[i][0]) + abs(new[1] - q[i][1]))
            q[i] = new
        if moved < 1e-9:
            break
    v = []
    for i in range(len(q) - 1):
        dx, dy = q[i + 1][0] - q[i][0], q[i + 1][1] - q[i][1]
        n = math.hypot(dx, dy)
        v.append((dx / n, dy / n) if n > 0 else (v[-1] if v else (0.0, 0.0)))
    g = v[-1][0] * b[0] + v[-1][1] * b[1] - v[0][0] * a[0] - v[0][1] * a[1]
    for i, (wx, wy, r) in enumerate(discs, start=1):
        ux, uy = v[i - 1][0] - v[i][0], v[i - 1][1] - v[i][1]
        g += ux * wx + uy * wy - r * math.hypot(ux, uy)
    return g


def _mst(G: list[list[float]], nodes: list[int]) -> float:
    """Weight of a minimum spanning tree of ``nodes`` under the weights G (Prim's algorithm)."""
    if len(nodes) < 2:
        return 0.0
    best = {n: G[nodes[0]][n] for n in nodes[1:]}
    total = 0.0
    while best:
        n = min(best, key=best.__getitem__)
        total += best.pop(n)
        row = G[n]
        for m in best:
            if row[m] < best[m]:
                best[m] = row[m]
    return total


def tour_bound(a: Point, b: Point, discs: Sequence[tuple[float, float, float]],
               max_leaves: int = 40, max_nodes: int = 4000) -> tuple[float, int]:
    """A lower bound (m) on any curve from a to b meeting every disc (x, y, r), in any order, and the number
    of orders bounded by their polygon (the others by gaps). See the module docstring."""
    k = len(discs)
    if k == 0:
        return math.hypot(b[0] - a[0], b[1] - a[1]), 1
    pts = [(a[0], a[1], 0.0)] + list(discs) + [(b[0], b[1], 0.0)]

    def gap(i: int, j: int) -> float:
        (x1, y1, r1), (x2, y2, r2) = pts[i], pts[j]
        return max(0.0, math.hypot(x2 - x1, y2 - y1) - r1 - r2)

    G = [[gap(i, j) for j in range(k + 2)] for i in range(k + 2)]
    best = _order_bound(a, b, discs)  # the route order first: usually the minimum
    leaves, nodes, open_min = 1, 0, math.inf
    route = tuple(range(1, k + 1))
    stack: list[tuple[tuple[int, ...], float]] = [((), 0.0)]
    while stack:
        prefix, cost = stack.pop()
        last = prefix[-1] if prefix else 0
        rest = [j for j in range(1, k + 1) if j not in prefix]
        # every order extending the prefix is at least this long: its remaining gaps form a spanning path of
        # {last} + rest + {b}, hence weigh at least a minimum spanning tree of those nodes
        lb = cost + _mst(G, [last, *rest, k + 1])
        if lb >= best:
            continue
        nodes += 1
        if nodes > max_nodes:  # search budget spent: the open prefixes enter with their gap bound
            open_min = min(open_min, lb)
            continue
        if not rest:
            if prefix != route:
                if leaves < max_leaves:
                    leaves += 1
                    best = min(best, _order_bound(a, b, [discs[j - 1] for j in prefix]))
                else:
                    open_min = min(open_min, lb)
            continue
        for j in rest:
            stack.append((prefix + (j,), cost + G[last][j]))
    return min(best, open_min), leaves
