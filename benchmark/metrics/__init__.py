"""Metrics the harness computes from a returned ``Path`` (never taken from the method).

Every column comes from a registered metric group (``benchmark.metrics.registry``; one module per group:
``size``, ``curvature``, ``continuity``, ``clearance``, ``ends``, ``route``, ``folds``). Exact over the
continuous curve (through ``methods.geometry``): max |kappa|, max |dkappa/ds|, joint gaps and jumps and the
continuity class, clearance to each safety circle and physical obstacle, end-point errors, and the arc length
where |kappa| exceeds kappa_max (root-bracketed on each Bézier's parameter). Sampled (every ``step`` m of arc
length, default 0.25 m): max deviation from the route (error <= kappa * step^2 / 8) and the fold test. Which
groups decide a path's validity, and how: ``benchmark.metrics.validity``.

Units: metres, radians, 1/m; headings CCW from +x, in the scenario's frame.

A worked example of adding a metric (a plugin module named in the run config's ``imports``; a module of this
package would define ``GROUP`` and add its name to ``registry.MODULES`` instead)::

    from benchmark.metrics.registry import Column, MetricGroup, register

    def _compute(ctx):                      # ctx: MetricContext (path, scenario, settings, joints, samples)
        return {"n_joints": len(ctx.joints)}

    register(MetricGroup(name="joint-count", doc="how many joints the path has",
                         columns=(Column("n_joints", "-", "int", "number of joints between pieces"),),
                         compute=_compute))
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

from methods.geometry import Path
from scenarios import Scenario

from .context import MetricContext, sample_points
from .curvature import kappa_excess_length
from .folds import fold_reason, polyline_self_intersects
from .registry import MetricError, column, columns, groups, setting_defaults
from .route import route_deviation, total_turning

__all__ = ["METRIC_COLUMNS", "path_metrics", "kappa_excess_length", "total_turning", "route_deviation",
           "polyline_self_intersects", "fold_reason", "empty_metrics", "sample_points", "MetricContext",
           "MetricError", "metric_settings"]


class _Columns(Mapping[str, str]):
    """Every registered column name -> its unit ("bool" for a flag), in column order (a live view of the
    registry)."""

    def __getitem__(self, name: str) -> str:
        try:
            c = column(name)
        except MetricError:
            raise KeyError(name) from None
        return "bool" if c.dtype == "bool" else c.unit

    def __iter__(self) -> Iterator[str]:
        return (c.name for c in columns())

    def __len__(self) -> int:
        return sum(1 for _ in columns())

    def __repr__(self) -> str:
        return f"METRIC_COLUMNS({dict(self)!r})"


#: every column ``path_metrics`` returns, with its unit ("bool" for a flag)
METRIC_COLUMNS: Mapping[str, str] = _Columns()


def empty_metrics() -> dict[str, Any]:
    """The metric columns of a row without a path: NaN numbers, None flags, "" texts."""
    return {c.name: c.empty for c in columns()}


def metric_settings(**settings: Any) -> dict[str, Any]:
    """The registered settings' defaults with ``settings`` applied (MetricError on an unknown name)."""
    out = setting_defaults()
    unknown = set(settings) - set(out)
    if unknown:
        raise MetricError(f"unknown metric setting(s) {sorted(unknown)}; allowed: {sorted(out)}")
    out.update(settings)
    return out


def path_metrics(path: Path, scenario: Scenario, **settings: Any) -> dict[str, Any]:
    """Every registered metric of ``path`` planned for ``scenario`` (the keys of ``METRIC_COLUMNS``).

    ``settings``: any of ``metric_settings()`` (``step`` (m), ``kappa_rtol``, ``clearance_tol`` (m), and those
    of plugin groups); the rest keep their defaults. ``kappa_violation``: max |kappa| > kappa_max * (1 +
    kappa_rtol). ``collision``: the path comes closer than the physical radius - clearance_tol to an obstacle
    centre; ``safety_violation`` the same with the safety radius. Clearances are NaN for a scenario without
    obstacles.
    """
    ctx = MetricContext(path, scenario, metric_settings(**settings))
    out: dict[str, Any] = {}
    for g in groups():
        vals = g.compute(ctx)
        names = [c.name for c in g.columns]
        if set(vals) != set(names):
            raise MetricError(f"metric group {g.name!r} returned {sorted(vals)}, but declares {sorted(names)}")
        out.update((n, vals[n]) for n in names)
    return out
