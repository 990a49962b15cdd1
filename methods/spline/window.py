"""The avoidance window shared by the spline optimisers (``casadi-bspline``, ``convex-bspline``).

An optimiser replaces one stretch of the route, from an ``entry`` point on the route before the obstacle(s)
to an ``exit`` point after them, by a clamped B-spline that leaves and rejoins the straight legs G2
(position, heading and zero curvature at both ends). The rest of the route is kept and smoothed by G2CBS
at its corners. This module chooses that stretch (``choose_window``), gives the fixed end control points
(``end_condition_controls``) and joins the pieces into one ``Path`` (``assemble``).

Choice of the window (documented interpretation, kept simple):

* An obstacle *touches the route* when its safety circle meets the route polyline, or meets the
  G2CBS-smoothed route (corner cuts). Each touching obstacle covers a station interval [s_in, s_out] of
  route arc length (where the polyline is inside its circle; for an obstacle met only by a corner cut, the
  closest station +- its safety radius).
* ``choose_window`` gives one window, from before the first touching obstacle to after the last
  (``choose_windows`` gives one per cluster of obstacles whose windows overlap): entry is the first
  station where the route enters any touching obstacle's circle inflated to radius
  ``2 R + lead_factor / kappa_max``, exit the last station where it leaves one (for an obstacle centred on
  the route: lead_factor turning radii plus R before and after its safety circle), clamped to the route's
  ends.
* With a ``reference`` path (e.g. the corrected G2CBS path), the window also covers the stretch where the
  reference leaves the route around the obstacles (the earlier entry and the later exit of the two rules).
* Entry and exit must leave the route's remaining corners their G2CBS distance d (eq. 19,
  ``methods.g2cbs.corner_d``): an entry that falls within d after a corner moves back to d before that
  corner (the corner's waypoint is then inside the window and dropped: the spline replaces it); the exit
  likewise. Waypoints strictly inside the window are dropped.
* ``Window.obstacles`` are the touching obstacles plus every obstacle whose safety circle comes within
  ``lead`` of the windowed part of the route (the spline may swing towards them).
* Held waypoints (``choose_windows(..., hold=True)``, the default, and the spline methods' ``locality="local"``):
  a window never contains a held waypoint (``methods.holding``: interior, farther than R + 3/kappa_max from
  every safety circle's centre, not a U-turn), nor its corner zone: each pass of the route through a safety
  circle (``obstacle_passes``: a route that comes back past a circle, e.g. a survey's next lane, passes it
  again) gets its own span, clamped to start at least d after the last held waypoint before it and to end at
  least d before the next one (d of eq. 19); spans that overlap are merged. The spline thus never swallows
  a survey's lane end or a far route corner: it leaves the route as late and rejoins it as soon as the lead
  and the held corners allow. An obstacle pass inside a held corner's zone raises ``WindowError``.

Units: metres, radians (CCW from +x), curvature 1/m.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, field

import numpy as np

from scenarios import Obstacle, Scenario

from ..g2cbs import (
    GAMMA_STRAIGHT,
    C2Choice,
    corner_d,
    deflection,
    path_from_corners,
    peak_curvature,
    smooth,
    smooth_corners,
)
from ..geometry import Line, Path
from ..holding import held_waypoints
from .common import ray_controls
from .stations import obstacle_interval, obstacle_passes, point_at_station, project_to_route, route_stations

__all__ = ["Window", "WindowError", "assemble", "assemble_windows", "assemble_windows_peak", "between",
           "choose_window", "choose_windows", "end_condition_controls", "route_stations", "point_at_station",
           "project_to_route", "obstacle_interval", "obstacle_passes", "path_polyline", "DEFAULT_LEAD_FACTOR"]

#: lead before/after the obstacles, in turning radii 1/kappa_max (plus the safety radius)
DEFAULT_LEAD_FACTOR = 3.0


class WindowError(ValueError):
    """No avoidance window can be placed on the route (the reason is in the message)."""


@dataclass(frozen=True)
class Window:
    """The stretch of route the spline replaces.

    entry, exit: (2,) points on the route (m); entry_heading, exit_heading: the legs' headings there (rad);
    entry_leg, exit_leg: indices of the legs holding them; prefix: route polyline from the first waypoint to
    entry (k, 2), ending at entry (k = 1 when entry is the first waypoint); suffix: from exit to the last
    waypoint, starting at exit; obstacles: the obstacles the spline must clear; entry_s, exit_s: route
    stations (m) of entry and exit; dropped: indices of the waypoints inside the window (inclusive of one
    coinciding with entry or exit); inner: the waypoints strictly between entry and exit (j, 2).
    """

    entry: np.ndarray
    exit: np.ndarray
    entry_heading: float
    exit_heading: float
    entry_leg: int
    exit_leg: int
    prefix: np.ndarray
    suffix: np.ndarray
    obstacles: tuple
    entry_s: float = 0.0
    exit_s: float = 0.0
    dropped: tuple = ()
    inner: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))

    @property
    def route(self) -> np.ndarray:
        """The route polyline the spline replaces: entry, the waypoints strictly inside, exit (k, 2), m."""
        return np.vstack([self.entry[None], np.asarray(self.inner).reshape(-1, 2), self.exit[None]])

    @property
    def chord(self) -> float:
        """Straight-line distance (m) from entry to exit."""
        return float(math.hypot(*(self.exit - self.entry)))

    @property
    def entry_tangent(self) -> np.ndarray:
        return np.array([math.cos(self.entry_heading), math.sin(self.entry_heading)])

    @property
    def exit_tangent(self) -> np.ndarray:
        return np.array([math.cos(self.exit_heading), math.sin(self.exit_heading)])


def _corner_ds(W: np.ndarray, kappa_max: float, c2: C2Choice | float) -> np.ndarray:
    """d (m, eq. 19) at every waypoint: 0 at the ends and at straight corners, inf at U-turns."""
    d = np.zeros(len(W))
    for i in range(1, len(W) - 1):
        g = deflection(W[i - 1], W[i], W[i + 1])
        if g >= GAMMA_STRAIGHT:
            d[i] = corner_d(g, kappa_max, c2)
    return d


def _smoothed_route(W: np.ndarray, kappa_max: float, c2) -> Path | None:
    try:
        return smooth(W, kappa_max, c2)
    except ValueError:
        return None


# -- the window ------------------------------------------------------------------------------------------
def _touching(scenario: Scenario, c2) -> list[tuple[Obstacle, float, float]]:
    W = scenario.waypoints
    smoothed = None
    out = []
    for ob in scenario.obstacles:
        R = ob.safety_radius
        iv = obstacle_interval(W, ob.center, R)
        if iv is None:
            if smoothed is None:
                smoothed = _smoothed_route(W, scenario.kappa_max, c2) or False
            if smoothed and smoothed.min_distance(ob.center) < R:
                s_c = float(project_to_route(W, ob.center)[0][0])
                iv = (s_c - R, s_c + R)
        if iv is not None:
            out.append((ob, iv[0], iv[1]))
    return out


#: path_polyline's results per path (a plan asks for its reference's polyline several times)
_POLYLINES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def path_polyline(path: Path, per_piece: int = 16) -> np.ndarray:
    """A cheap polyline through a path (m): each line's end points, ``per_piece`` + 1 points uniform in the
    parameter of every other piece (Bézier t, or arc length for arcs). Needs no arc-length inversion.
    Kept per path (read-only; the path's pieces never change)."""
    cached = _POLYLINES.get(path)
    if cached is not None and cached[0] == per_piece:
        return cached[1]
    from ..geometry import Bezier

    pts = [np.asarray(path.pieces[0].start, dtype=float)[None]]
    for piece in path.pieces:
        if isinstance(piece, Line):
            pts.append(np.asarray(piece.end, dtype=float)[None])
        elif isinstance(piece, Bezier):
            pts.append(piece.point_t(np.linspace(0.0, 1.0, per_piece + 1)[1:]))
        else:
            pts.append(piece.point_at(np.linspace(0.0, piece.length, per_piece + 1)[1:]))
    out = np.vstack(pts)
    keep = np.concatenate([[True], np.hypot(*np.diff(out, axis=0).T) > 0.0])
    out = out[keep]
    out.flags.writeable = False
    _POLYLINES[path] = (per_piece, out)
    return out


def _reference_stations(scenario: Scenario, reference: Path) -> tuple[np.ndarray, np.ndarray]:
    """The route stations (m) of the reference's polyline points (``path_polyline``) and whether each is off
    the route (farther than 1e-6 m, scaled by the coordinates)."""
    W = scenario.waypoints
    pts = path_polyline(reference)
    st, dist = project_to_route(W, pts)
    tol = 1e-6 * max(1.0, float(np.max(np.abs(W))))
    return st, dist > tol


def _reference_span(scenario: Scenario, reference: Path, s_lo: float, s_hi: float,
                    stations: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[float, float]:
    """Route stations where ``reference`` leaves the route before the obstacles and rejoins it after: the
    runs of reference points off the route polyline (> 1e-6 m scaled) whose stations overlap [s_lo, s_hi]
    (points from ``path_polyline``; a run is bounded by its last on-route neighbours). ``stations``: the
    ``_reference_stations`` of the reference when already computed."""
    st, off = _reference_stations(scenario, reference) if stations is None else stations
    n = len(off)
    edge = np.diff(np.concatenate([[False], off, [False]]).astype(np.int8))
    first, last = np.nonzero(edge == 1)[0], np.nonzero(edge == -1)[0] - 1  # each run of off points
    a, b = st[np.maximum(first - 1, 0)], st[np.minimum(last + 1, n - 1)]
    hit = (np.minimum(a, b) <= s_hi) & (np.maximum(a, b) >= s_lo)
    lo, hi = s_lo, s_hi
    if np.any(hit):
        lo = min(lo, float(np.min(a[hit])), float(np.min(b[hit])))
        hi = max(hi, float(np.max(a[hit])), float(np.max(b[hit])))
    return lo, hi


def _check_ends(scenario: Scenario) -> None:
    W = scenario.waypoints
    for ob in scenario.obstacles:
        for end, name in ((W[0], "first"), (W[-1], "last")):
            if math.hypot(*(end - ob.center)) <= ob.safety_radius:
                raise WindowError(f"the {name} waypoint {end.tolist()} is inside the safety circle of {ob!r}: "
                                  "the route cannot be left and rejoined outside it")


def _raw_span(scenario: Scenario, group, reference: Path | None, lead_factor: float) -> tuple[float, float]:
    """Stations (before the corner adjustment) of a window around the touching obstacles ``group``."""
    W = scenario.waypoints
    s_lo = min(t[1] for t in group)
    s_hi = max(t[2] for t in group)
    # lead: entry/exit outside every touching circle inflated to 2 R + lead_factor / kappa_max (for an
    # obstacle centred on the route: lead_factor turning radii + R before the circle along the route)
    s_e, s_x = s_lo, s_hi
    for ob, _, _ in group:
        iv = obstacle_interval(W, ob.center, 2.0 * ob.safety_radius + lead_factor / scenario.kappa_max)
        if iv is not None:
            s_e, s_x = min(s_e, iv[0]), max(s_x, iv[1])
    if reference is not None:
        r_lo, r_hi = _reference_span(scenario, reference, s_lo, s_hi)
        s_e, s_x = min(s_e, r_lo), max(s_x, r_hi)
    return s_e, s_x


def _adjust(W: np.ndarray, cum: np.ndarray, d: np.ndarray, s_e: float, s_x: float,
            held: np.ndarray | None = None) -> tuple[float, float]:
    """Move entry/exit off the remaining corners' G2CBS zones (see the module docstring); a held waypoint
    (``held``) is never dropped: ``WindowError`` when that would be needed (its leg cannot hold its corner
    and the window's end). A U-turn next to the window (no G2CBS corner fits it) raises ``WindowError``."""
    total = float(cum[-1])
    slack = 0.0 if held is None else 1e-12 * max(1.0, total)  # the round-off of a clamp at a zone's end
    # entry: at least d_j after the waypoint W_j that starts its leg, else move to d_j before W_j
    s_e = max(s_e, 0.0)
    while True:
        _, j = point_at_station(W, s_e, "after")
        if s_e - cum[j] >= d[j] - slack or j == 0:
            break
        if not math.isfinite(d[j]):
            raise WindowError(f"waypoint {j} is a U-turn next to the avoidance window: no G2CBS corner fits")
        if held is not None and held[j]:
            raise WindowError(f"the window's entry falls within the corner zone of held waypoint {j}")
        s_e = max(cum[j] - d[j], 0.0)
    s_x = min(s_x, total)
    while True:
        _, j = point_at_station(W, s_x, "before")
        if cum[j + 1] - s_x >= d[j + 1] - slack or j == len(W) - 2:
            break
        if not math.isfinite(d[j + 1]):
            raise WindowError(f"waypoint {j + 1} is a U-turn next to the avoidance window: no G2CBS corner fits")
        if held is not None and held[j + 1]:
            raise WindowError(f"the window's exit falls within the corner zone of held waypoint {j + 1}")
        s_x = min(cum[j + 1] + d[j + 1], total)
    return s_e, s_x


def _make_window(scenario: Scenario, group, s_e: float, s_x: float, lead_factor: float) -> Window:
    W = np.asarray(scenario.waypoints, dtype=float)
    cum = route_stations(W)
    entry, e_leg = point_at_station(W, s_e, "after")
    exit_, x_leg = point_at_station(W, s_x, "before")
    heading = [math.atan2(*(W[k + 1] - W[k])[::-1]) for k in range(len(W) - 1)]
    scale = max(1.0, float(np.max(np.abs(W))))
    eps = 1e-9 * scale
    prefix = [W[k] for k in range(len(W)) if cum[k] < s_e - eps] + [entry]
    suffix = [exit_] + [W[k] for k in range(len(W)) if cum[k] > s_x + eps]
    dropped = tuple(k for k in range(len(W)) if s_e - eps <= cum[k] <= s_x + eps)
    # obstacles the spline must clear: the group's and those near the windowed route
    lead = lead_factor / scenario.kappa_max + max(t[0].safety_radius for t in group)
    inner_pts = np.array([W[k] for k in dropped if s_e < cum[k] < s_x]).reshape(-1, 2)
    inner = np.vstack([entry[None], inner_pts, exit_[None]])
    chosen = []
    group_ids = {id(t[0]) for t in group}
    for ob in scenario.obstacles:
        if id(ob) in group_ids:
            chosen.append(ob)
            continue
        dist = float(project_to_route(inner, ob.center)[1][0])
        if dist - ob.safety_radius < lead:
            chosen.append(ob)
    return Window(entry=entry, exit=exit_, entry_heading=heading[e_leg], exit_heading=heading[x_leg],
                  entry_leg=e_leg, exit_leg=x_leg, prefix=np.array(prefix), suffix=np.array(suffix),
                  obstacles=tuple(chosen), entry_s=float(s_e), exit_s=float(s_x), dropped=dropped,
                  inner=inner_pts)


def _passes(scenario: Scenario, c2) -> list[tuple[Obstacle, float, float]]:
    """Each pass of the route through the safety circle of a touching obstacle (``obstacle_passes``), as
    (obstacle, s_in, s_out); an obstacle met only by the smoothed route's corner cut gives one pass, the
    closest station +- its safety radius."""
    W = scenario.waypoints
    smoothed = None
    out = []
    for ob in scenario.obstacles:
        R = ob.safety_radius
        ps = obstacle_passes(W, ob.center, R)
        if not ps:
            if smoothed is None:
                smoothed = _smoothed_route(W, scenario.kappa_max, c2) or False
            if smoothed and smoothed.min_distance(ob.center) < R:
                s_c = float(project_to_route(W, ob.center)[0][0])
                ps = [(s_c - R, s_c + R)]
        out += [(ob, lo, hi) for lo, hi in ps]
    return out


def _pass_span(scenario: Scenario, ob: Obstacle, s_lo: float, s_hi: float, reference: Path | None,
               lead_factor: float, stations=None) -> tuple[float, float]:
    """Stations of the span of one pass [s_lo, s_hi] (before the held clamp and the corner adjustment): the
    pass of the circle inflated to 2 R + lead_factor / kappa_max that holds it, and the stretch where the
    reference leaves the route around it (``stations``: the reference's ``_reference_stations``)."""
    s_e, s_x = s_lo, s_hi
    big = 2.0 * ob.safety_radius + lead_factor / scenario.kappa_max
    for lo, hi in obstacle_passes(scenario.waypoints, ob.center, big):
        if lo <= s_hi and hi >= s_lo:
            s_e, s_x = min(s_e, lo), max(s_x, hi)
    if reference is not None:
        r_lo, r_hi = _reference_span(scenario, reference, s_lo, s_hi, stations)
        s_e, s_x = min(s_e, r_lo), max(s_x, r_hi)
    return s_e, s_x


def _held_clamp(cum: np.ndarray, d: np.ndarray, held_idx: np.ndarray, s_lo: float, s_hi: float, s_e: float,
                s_x: float, what: str) -> tuple[float, float]:
    """The span [s_e, s_x] clamped to leave every held waypoint k its corner zone [cum_k - d_k, cum_k + d_k]:
    at least d after the last held waypoint before the pass [s_lo, s_hi], at least d before the next.
    ``WindowError`` when the pass itself reaches into such a zone."""
    st = cum[held_idx]
    i = int(np.searchsorted(st, s_lo, side="right"))  # held waypoints [0, i) lie at or before s_lo
    j = int(np.searchsorted(st, s_hi, side="left"))  # held waypoints [j, end) lie at or after s_hi
    if j != i:  # a held waypoint on the pass (only for a pass of the smoothed corner cut, or a point pass)
        k = int(held_idx[min(i, j)])
        raise WindowError(f"{what} spans held waypoint {k}: the window may not replace it")
    # exactly at the corner zone's end (no sliver of line between the spline and the corner's spiral;
    # _adjust allows the round-off of this subtraction)
    lo = float(cum[held_idx[i - 1]] + d[held_idx[i - 1]]) if i > 0 else 0.0
    hi = float(cum[held_idx[j]] - d[held_idx[j]]) if j < len(held_idx) else float(cum[-1])
    if lo > s_lo or hi < s_hi:
        k = int(held_idx[i - 1]) if lo > s_lo else int(held_idx[j])
        raise WindowError(f"{what} reaches into the G2CBS corner zone of held waypoint {k} (d = {d[k]:.4g} m): "
                          "no window fits between the held corners")
    return max(s_e, lo), min(s_x, hi)


def _merge_spans(spans: list[list]) -> list[list]:
    """Spans [s_e, s_x, items] (stations in m) sorted by entry, those that overlap or meet merged into one
    (the union of their stations, their items joined in order)."""
    spans = sorted(spans, key=lambda sp: sp[0])
    merged = [spans[0]]
    for sp in spans[1:]:
        cur = merged[-1]
        if sp[0] <= cur[1]:
            cur[1] = max(cur[1], sp[1])
            cur[2] = cur[2] + sp[2]
        else:
            merged.append(sp)
    return merged


def _held_spans(scenario: Scenario, reference: Path | None, lead_factor: float, c2) -> list[list]:
    """The merged spans [s_e, s_x, passes] of ``choose_windows(..., hold=True)``, in route order."""
    W = np.asarray(scenario.waypoints, dtype=float)
    passes = _passes(scenario, c2)
    if not passes:
        return []
    cum = route_stations(W)
    d = _corner_ds(W, scenario.kappa_max, c2)
    held = held_waypoints(W, scenario.obstacles, scenario.kappa_max)
    held_idx = np.nonzero(held)[0]
    stations = _reference_stations(scenario, reference) if reference is not None else None
    spans = []
    for t in passes:
        ob, s_lo, s_hi = t
        what = f"the pass of the route through the safety circle of {ob!r} (stations {s_lo:.4g} m to {s_hi:.4g} m)"
        span = _pass_span(scenario, ob, s_lo, s_hi, reference, lead_factor, stations)
        s_e, s_x = _held_clamp(cum, d, held_idx, s_lo, s_hi, *span, what)
        s_e, s_x = _adjust(W, cum, d, s_e, s_x, held)
        spans.append([s_e, s_x, [t]])
    return _merge_spans(spans)


def _validate_lead(lead_factor) -> None:
    if not (isinstance(lead_factor, (int, float)) and math.isfinite(lead_factor) and lead_factor >= 0):
        raise WindowError(f"lead_factor must be a finite number >= 0 (turning radii), got {lead_factor!r}")


def choose_window(scenario: Scenario, reference: Path | None = None,
                  lead_factor: float = DEFAULT_LEAD_FACTOR, c2: C2Choice | float = "exact") -> Window | None:
    """The one window covering every touching obstacle (see the module docstring), or None when no obstacle
    touches the route (nor the G2CBS-smoothed route). Raises ``WindowError`` saying why none can be placed
    (first or last waypoint inside a safety circle, a U-turn corner next to the window)."""
    _validate_lead(lead_factor)
    _check_ends(scenario)
    touching = _touching(scenario, c2)
    if not touching:
        return None
    W = np.asarray(scenario.waypoints, dtype=float)
    s_e, s_x = _raw_span(scenario, touching, reference, lead_factor)
    s_e, s_x = _adjust(W, route_stations(W), _corner_ds(W, scenario.kappa_max, c2), s_e, s_x)
    return _make_window(scenario, touching, s_e, s_x, lead_factor)


def choose_windows(scenario: Scenario, reference: Path | None = None,
                   lead_factor: float = DEFAULT_LEAD_FACTOR, c2: C2Choice | float = "exact",
                   hold: bool = True) -> list[Window]:
    """Disjoint windows, in route order, one per cluster of touching obstacles. ``hold=True`` (the
    default): one span per pass of the route through a safety circle, clamped off the held waypoints'
    corner zones (module docstring; ``WindowError`` when a pass reaches into one); ``hold=False``: each
    obstacle gets the span ``choose_window`` would give it alone (lead, reference, corner zones), which may
    contain any waypoint. Spans that overlap or meet are merged. Far-apart obstacles (on different legs of a
    long route) thus get short windows each, instead of one window spanning everything between them. []
    when no obstacle touches the route."""
    _validate_lead(lead_factor)
    _check_ends(scenario)
    if hold:
        return [_make_window(scenario, grp, s_e, s_x, lead_factor)
                for s_e, s_x, grp in _held_spans(scenario, reference, lead_factor, c2)]
    touching = _touching(scenario, c2)
    if not touching:
        return []
    W = np.asarray(scenario.waypoints, dtype=float)
    cum = route_stations(W)
    d = _corner_ds(W, scenario.kappa_max, c2)
    spans = []
    for t in touching:
        s_e, s_x = _adjust(W, cum, d, *_raw_span(scenario, [t], reference, lead_factor))
        spans.append([s_e, s_x, [t]])
    return [_make_window(scenario, grp, s_e, s_x, lead_factor) for s_e, s_x, grp in _merge_spans(spans)]


# -- end conditions --------------------------------------------------------------------------------------
def end_condition_controls(window: Window, n_ctrl: int, degree: int = 3,
                           step: float | None = None, ratio: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """The fixed first and last three control points (each (3, 2), m) of a clamped B-spline from
    ``window.entry`` to ``window.exit``: P0 = entry, P1 = entry + step t, P2 = entry + 2 step t along the
    entry tangent t; and P_{n-1} = exit, P_{n-2} = exit - step t', P_{n-3} = exit - 2 step t'.

    For a clamped B-spline r(0) = P0, r'(0) is parallel to P1 - P0, and r''(0) is a combination of P1 - P0
    and P2 - P1; P0, P1, P2 collinear on the entry ray gives the position, the heading and zero curvature
    at the start (any degree >= 2), and likewise at the end: the spline joins the straight legs G2.
    ``step`` (m) defaults to the chord / (n_ctrl - 1), the spacing of a straight spline with uniform knots.
    Returned ``(head, tail)`` with tail ordered P_{n-3}, P_{n-2}, P_{n-1}.

    ``ratio`` (> 0) sets |P2 - P1| = ratio * step (and |P_{n-3} - P_{n-2}| likewise); the default 1 is the
    equal spacing above. With uniform clamped knots ratio = 2 also makes r''(0) = 0 (the first two
    derivative control points equal), which ``convex-bspline`` needs for its curvature certificate; the
    end conditions (position, heading, zero curvature) hold for every ratio.
    """
    if degree < 2:
        raise ValueError(f"degree must be >= 2 for zero end curvature, got {degree}")
    if n_ctrl < 6:
        raise ValueError(f"n_ctrl must be >= 6 (three fixed control points at each end), got {n_ctrl}")
    if step is None:
        step = window.chord / (n_ctrl - 1)
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"step must be a finite number > 0 m, got {step!r}")
    if not (isinstance(ratio, (int, float)) and math.isfinite(ratio) and ratio > 0):
        raise ValueError(f"ratio must be a finite number > 0, got {ratio!r}")
    head, tail = ray_controls(window.entry, window.entry_tangent, window.exit, window.exit_tangent,
                              (step, ratio * step, step, ratio * step))
    return np.array(head), np.array(tail)


# -- assembly --------------------------------------------------------------------------------------------
def _smooth_part(points: np.ndarray, kappa_max: float, c2, peaks: list | None = None) -> list:
    """The pieces of the G2CBS-smoothed polyline ``points`` (those of ``smooth``); with ``peaks``, each
    corner's peak curvature (1/m, ``equations.peak_curvature``: the exact maximum of its spirals, errata E5)
    is appended to it."""
    if len(points) < 2:
        return []
    if len(points) == 2:
        return [Line(points[0], points[1])] if math.hypot(*(points[1] - points[0])) > 0 else []
    W = np.asarray(points, dtype=float)
    corners = smooth_corners(W, kappa_max, c2)
    if peaks is not None:
        peaks += [peak_curvature(float(c.gamma), float(c.d), c2) for c in corners]
    return list(path_from_corners(W, corners).pieces)


def assemble(scenario: Scenario, window: Window, spline_path: Path, c2: C2Choice | float = "exact") -> Path:
    """One ``Path``: the G2CBS-smoothed prefix (first waypoint to entry), the spline, and the smoothed
    suffix (exit to last waypoint). The prefix ends and the suffix starts with straight pieces along the
    legs, so the joints are G2 when the spline meets the end conditions. Raises ``SmoothingError`` when the
    prefix or suffix cannot be smoothed (a leg too short for its corners, a U-turn)."""
    pieces = _smooth_part(window.prefix, scenario.kappa_max, c2)
    pieces += list(spline_path.pieces)
    pieces += _smooth_part(window.suffix, scenario.kappa_max, c2)
    return Path(pieces)


def between(scenario: Scenario, s_a: float, s_b: float) -> np.ndarray:
    """The route polyline from station s_a to station s_b (m): the two points and the waypoints between."""
    W = np.asarray(scenario.waypoints, dtype=float)
    cum = route_stations(W)
    eps = 1e-9 * max(1.0, float(np.max(np.abs(W))))
    a, _ = point_at_station(W, s_a, "after")
    b, _ = point_at_station(W, s_b, "before")
    return np.vstack([a[None], *[W[k][None] for k in range(len(W)) if s_a + eps < cum[k] < s_b - eps], b[None]])


def assemble_windows(scenario: Scenario, windows: list[Window], spline_paths: list[Path],
                     c2: C2Choice | float = "exact") -> Path:
    """One ``Path`` from disjoint windows in route order (``choose_windows``) and their splines: the
    G2CBS-smoothed route before the first window, between consecutive windows, and after the last."""
    return assemble_windows_peak(scenario, windows, spline_paths, c2)[0]


def assemble_windows_peak(scenario: Scenario, windows: list[Window], spline_paths: list[Path],
                          c2: C2Choice | float = "exact") -> tuple[Path, float]:
    """``assemble_windows`` and the largest peak curvature (1/m) of the smoothed route's corners outside the
    windows (their exact maxima by the closed form of errata E5, ``equations.peak_curvature``; 0 without a
    corner): what a verification needs of those parts instead of maximising every spiral numerically."""
    if len(windows) != len(spline_paths) or not windows:
        raise ValueError("assemble_windows needs one spline per window, and at least one window")
    kappa, peaks = scenario.kappa_max, []
    pieces = _smooth_part(windows[0].prefix, kappa, c2, peaks)
    for k, (w, sp) in enumerate(zip(windows, spline_paths, strict=True)):
        pieces += list(sp.pieces)
        if k + 1 < len(windows):
            pieces += _smooth_part(between(scenario, w.exit_s, windows[k + 1].entry_s), kappa, c2, peaks)
    pieces += _smooth_part(windows[-1].suffix, kappa, c2, peaks)
    return Path(pieces), max(peaks, default=0.0)
