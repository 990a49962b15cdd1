"""Figures of one scenario in the style of the seed paper's Figure 3: the route, the obstacle with its
safety margin, each method's intermediate waypoints and smoothed path; below, curvature along arc length
with the +/- kappa_max limits."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path as FsPath

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from methods import get_method  # noqa: E402
from scenarios import Scenario, load_case  # noqa: E402

from . import palette  # noqa: E402

__all__ = ["plot_case", "plot_scenario"]


def plot_scenario(scenario: Scenario, file: str | FsPath, methods: Sequence[str] = ("g2cbs-paper",),
                  title: str | None = None, step: float | None = None) -> dict[str, object]:
    """Plan ``scenario`` with each method and save the two-panel figure to ``file`` (PNG, or any format
    matplotlib infers from the suffix). Returns each method's ``PlanResult``."""
    results = {}
    fig, (ax, axk) = plt.subplots(2, 1, figsize=(8, 8.5), gridspec_kw={"height_ratios": [2.2, 1]})
    W = scenario.waypoints
    ax.plot(W[:, 0], W[:, 1], "--", color=palette.ROUTE, lw=0.9, label="route")
    ax.plot(W[:, 0], W[:, 1], "s", color=palette.ROUTE, ms=4)
    for o in scenario.obstacles:
        ax.add_patch(plt.Circle(o.center, o.radius, color=palette.OBSTACLE, alpha=0.6, lw=0))
        ax.add_patch(plt.Circle(o.center, o.safety_radius, fill=False, ls="--", color=palette.SAFETY, lw=0.9))
    kmax = scenario.kappa_max
    for name in methods:
        colour = palette.colour(name)  # the colour the report gives this method
        res = get_method(name).plan(scenario)
        results[name] = res
        iw = res.info.get("intermediate_waypoints") if res.info else None
        if iw is not None and len(iw):
            iw = np.asarray(iw)
            ax.plot(iw[:, 0], iw[:, 1], "o", ms=4, mfc="none", color=colour)
            for k, p in enumerate(iw):
                ax.annotate(f"W{k}", p, textcoords="offset points", xytext=(3, 3), fontsize=7, color=colour)
        if res.path is None:
            ax.plot([], [], color=colour, label=f"{name}: {res.status}")
            continue
        path = res.path
        ds = step or max(path.length / 4000.0, 1e-3)
        pts = path.sample(ds)
        clearance = path.clearance(scenario.obstacles)
        ax.plot(pts[:, 0], pts[:, 1], color=colour, lw=1.6,
                label=f"{name}: {res.status}, clearance {clearance:+.2f} m")
        s = path.stations(ds)
        axk.plot(s, path.curvature_at(s), color=colour, lw=1.2, label=name)
    for sign in (1, -1):
        axk.axhline(sign * kmax, color="k", ls=":", lw=0.9)
    axk.set_xlabel("arc length s (m)")
    axk.set_ylabel("curvature (1/m)")
    if axk.get_legend_handles_labels()[0]:
        axk.legend(fontsize=8, loc="upper right")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"{scenario.name or 'scenario'} (kappa_max = {kmax:g} 1/m)")
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    FsPath(file).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(file, dpi=130)
    plt.close(fig)
    return results


def plot_case(name: str, file: str | FsPath, methods: Sequence[str] = ("g2cbs-paper",)) -> dict[str, object]:
    """``plot_scenario`` for the shipped case ``name`` (``paper-I`` ... ``paper-V``)."""
    return plot_scenario(load_case(name), file, methods)
