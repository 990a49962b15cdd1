"""A figure of one encounter: the route, the obstacle(s), the sonar sector at each detection, the path flown
before it, every replanned path, and the vehicle's track (planning frame, metres)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["plot_encounter"]


def plot_encounter(result, file=None, ax=None, title: str | None = None):
    """Draw ``result`` (a ``benchmark.sim.encounter.EncounterResult``) on ``ax`` (a new figure when None) and
    save it to ``file`` when given. Returns the figure."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, Wedge

    fig = None
    if ax is None:
        fig = Figure(figsize=(8, 6.5), layout="constrained")
        ax = fig.subplots()
    sc, row, hist = result.base.scenario, result.row, result.history
    for o in sc.obstacles:
        ax.add_patch(Circle(tuple(o.center), o.radius, color="0.55", alpha=0.7, lw=0))
        ax.add_patch(Circle(tuple(o.center), o.safety_radius, fill=False, ls="--", color="0.35", lw=0.8))
    W = sc.waypoints
    ax.plot(W[:, 0], W[:, 1], ":", color="0.5", lw=0.9, marker="o", ms=3, label="route")
    if result.base.track is not None:
        p0 = result.base.track.path.sample(max(result.base.track.length / 3000, 0.05))
        ax.plot(p0[:, 0], p0[:, 1], "-", color="C0", lw=0.8, alpha=0.6, label=f"path before detection "
                f"({row['initial_source']})")
    son = result.base.params.sonar
    if hist is not None and result.tracker is not None:
        steps = result.base.params.track.dt
        for j, t in enumerate(result.tracker.first_seen):
            if t is None:
                continue
            k = int(round(t / steps))
            x, y, psi = hist.x[k], hist.y[k], hist.psi[k]
            ax.add_patch(Wedge((x, y), son.range, math.degrees(psi - son.half_angle),
                               math.degrees(psi + son.half_angle), color="C2", alpha=0.12, lw=0))
            ax.plot([x], [y], "^", color="C2", ms=6, label="detection" if j == 0 else None)
    for i, p in enumerate(result.plans):
        if p.path is not None:
            q = p.path.sample(max(p.path.length / 3000, 0.05))
            ax.plot(q[:, 0], q[:, 1], "--", color="C1", lw=1.0, label="replanned path" if i == 0 else None)
        if math.isfinite(p.start[0]):
            ax.plot([p.start[0]], [p.start[1]], "x" if p.status != "ok" else "s", color="C3" if p.status != "ok"
                    else "C1", ms=5, label=None)
    if hist is not None:
        x, y = np.array([*hist.x, hist.x_end]), np.array([*hist.y, hist.y_end])
        ax.plot(x, y, "-", color="k", lw=1.3, label="flown track")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    verdict = "success" if row["success"] else ("collision" if row["collision"] else "not finished")
    ax.set_title(title or f"{sc.name}, {row['method']}, D = {son.range:g} m: {verdict}, first plan "
                 f"{row['first_plan_status'] or '–'}", fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    if file is not None and fig is not None:
        fig.savefig(file, dpi=110)
    return fig if fig is not None else ax.figure
