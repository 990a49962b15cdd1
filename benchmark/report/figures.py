"""The report's figures (matplotlib, PNG), from the rows of a run and its stored exact paths only (nothing is
re-planned). Every method has one colour everywhere (``benchmark.report.palette``); statistics are over valid
rows, as in the tables.

* ``plan_time_box.png``: plan time per valid row (first plan and repeated median), log scale;
* ``length_ratio.png``: path length / route length of the valid paths;
* ``clearance.png``: clearance of the valid paths to the safety circles, symlog scale (a few paths hundreds of
  metres away do not flatten the ones that pass close);
* ``paths_overlay.png`` / ``curvature_profiles.png``: every method's path on a few representative scenarios,
  and kappa / kappa_max along the arc length;
* ``valid_by_stratum.png``: valid % against the strata of difficulty, with 95 % Wilson intervals;
* ``time_vs_excess.png``: per method, median plan time on a new scenario against median length excess;
* ``length_excess_ecdf.png`` and ``worst_excess.png`` (with the reference columns): the distribution of the
  length excess over the physical reference, and each method's valid path of largest excess beside the
  reference witness.
"""

from __future__ import annotations

import json
from pathlib import Path as FsPath

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from scenarios.families import family_names, make_scenario  # noqa: E402

from . import palette  # noqa: E402
from .stats import attempted, best_excess, valid_of  # noqa: E402
from .tables import STRATA, strata_table  # noqa: E402

__all__ = ["write_figures", "representative", "scenario_of", "draw_scene"]

_DPI = 110


def _labels(df) -> list[str]:
    return sorted(df["method_label"].unique())


def _save(fig, out: FsPath, name: str) -> str:
    fig.savefig(out / name, dpi=_DPI, bbox_inches="tight")
    plt.close(fig)
    return name


def _box(df, col, title, ylabel, fname, out, scale="linear", linthresh=1.0, bottom=None):
    d = df[valid_of(df)]
    labels = _labels(df)
    data = [pd.to_numeric(d.loc[d["method_label"] == m, col], errors="coerce").dropna().to_numpy() for m in labels]
    if not any(len(x) for x in data):
        return None
    fig, ax = plt.subplots(figsize=(1.3 * len(labels) + 2, 4))
    parts = ax.boxplot([x if len(x) else [np.nan] for x in data], showfliers=True, patch_artist=True)
    for patch, m in zip(parts["boxes"], labels, strict=True):
        patch.set_facecolor(palette.colour(m))
        patch.set_alpha(0.6)
    ax.set_xticks(range(1, len(labels) + 1), [f"{m}\n(n={len(x)})" for m, x in zip(labels, data, strict=True)],
                  fontsize=8)
    if scale == "symlog":
        ax.set_yscale("symlog", linthresh=linthresh)
    elif scale == "log":
        ax.set_yscale("log")
    if bottom is not None:
        ax.set_ylim(bottom=bottom)
    ax.set_title(title, fontsize=10)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    return _save(fig, out, fname)


def _plan_time(df, out):
    d = df[valid_of(df)]
    labels = _labels(df)
    if d.empty:
        return None
    fig, ax = plt.subplots(figsize=(1.5 * len(labels) + 2, 4))
    for i, m in enumerate(labels):
        g = d[d["method_label"] == m]
        for dx, col, hatch in ((-0.18, "plan_time_first", "//"), (0.18, "plan_time", "")):
            if col not in g:
                continue
            x = pd.to_numeric(g[col], errors="coerce").dropna().to_numpy() * 1e3
            if not len(x):
                continue
            b = ax.boxplot([x], positions=[i + 1 + dx], widths=0.3, patch_artist=True, showfliers=True)
            b["boxes"][0].set_facecolor(palette.colour(m))
            b["boxes"][0].set_alpha(0.6)
            b["boxes"][0].set_hatch(hatch)
    ax.set_xticks(range(1, len(labels) + 1),
                  [f"{m}\n(n={int((d['method_label'] == m).sum())})" for m in labels], fontsize=8)
    ax.set_yscale("log")
    ax.set_ylabel("plan time (ms)")
    ax.set_title("plan time per valid path: first plan of the scenario (hatched) and repeated median", fontsize=10)
    ax.grid(True, alpha=0.3)
    return _save(fig, out, "plan_time_box.png")


def representative(df: pd.DataFrame, paths: dict, k: int = 6, lead: int = 3) -> list[tuple[str, int]]:
    """(family, index) of up to ``k`` scenarios with stored paths, families in registry order: up to ``lead``
    of the first family (the paper cases), then one of each other family, then more of them."""
    d = df[df["job_id"].isin(paths.keys())]
    names = family_names()
    keys = d.loc[d["family"].isin(names), ["family", "index"]].drop_duplicates()  # scenarios it can rebuild
    order = {f: i for i, f in enumerate(names)}
    firsts = keys.sort_values("index").groupby("family").head(1)
    rest = keys.drop(firsts.index)
    pick = []
    for src in (firsts, rest):
        src = src.assign(o=src["family"].map(order).fillna(len(names))).sort_values(["o", "index"])
        pick += [(f, int(i)) for f, i in zip(src["family"], src["index"], strict=True)]
    first = names[0] if names else None
    head = [p for p in pick if p[0] == first][:lead]
    others = [p for p in pick if p[0] != first]
    return (head + others)[:k]


def scenario_of(row):
    """The scenario of a run's row, rebuilt from its identity (family, seed, index, overrides)."""
    return make_scenario(row["family"], int(row["seed"]), int(row["index"]), **json.loads(row["overrides"] or "{}"))


def draw_scene(ax, sc) -> None:
    """Route (dashed, waypoints marked), obstacles (filled) and safety circles (thin outline) on ``ax``."""
    W = sc.waypoints
    ax.plot(W[:, 0], W[:, 1], "--", color=palette.ROUTE, lw=0.8, marker="o", ms=2.5, label="route")
    for o in sc.obstacles:
        ax.add_patch(plt.Circle(o.center, o.radius, color=palette.OBSTACLE, alpha=0.6, lw=0))
        ax.add_patch(plt.Circle(o.center, o.safety_radius, fill=False, lw=0.8, color=palette.SAFETY))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _overlay(df, paths, picks, out):
    if not picks:
        return None, None
    n = len(picks)
    cols = 3 if n > 2 else n
    rows_ = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows_, cols, figsize=(5 * cols, 4.4 * rows_), squeeze=False)
    fig2, axes2 = plt.subplots(rows_, cols, figsize=(5 * cols, 3.2 * rows_), squeeze=False)
    shown: dict[str, str] = {}
    for ax, ax2, (fam, idx) in zip(axes.flat, axes2.flat, picks, strict=False):
        d = df[(df["family"] == fam) & (df["index"] == idx)]
        sc = scenario_of(d.iloc[0])
        draw_scene(ax, sc)
        for _, r in d.sort_values("method_label").iterrows():
            m, p = r["method_label"], paths.get(r["job_id"])
            if p is None:
                continue
            pts = p.sample(max(p.length / 1500.0, 1e-3))
            ls = "-" if bool(r.get("valid", False)) else ":"
            ax.plot(pts[:, 0], pts[:, 1], ls, color=palette.colour(m), lw=1.2)
            s = p.stations(max(p.length / 1500.0, 1e-3))
            ax2.plot(s, p.curvature_at(s) / sc.kappa_max, ls, color=palette.colour(m), lw=1)
            shown[m] = palette.colour(m)
        ax.set_title(f"{sc.name} (κmax = {sc.kappa_max:g} 1/m)", fontsize=9)
        for sign in (1.0, -1.0):
            ax2.axhline(sign, color="r", lw=0.6, ls="--")
        ax2.set_title(f"{sc.name}", fontsize=9)
        ax2.set_xlabel("arc length s (m)")
        ax2.set_ylabel("κ / κmax")
        ax2.set_ylim(-2.0, 2.0)
    for ax in list(axes.flat)[n:] + list(axes2.flat)[n:]:
        ax.axis("off")
    handles = [plt.Line2D([], [], color=c, lw=1.5, label=m) for m, c in shown.items()]
    handles += [plt.Line2D([], [], color="0.3", ls=":", label="dotted: not valid"),
                plt.Line2D([], [], color=palette.ROUTE, ls="--", label="route")]
    for f in (fig, fig2):
        f.tight_layout()
        f.legend(handles=handles, loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8, frameon=False)
    return _save(fig, out, "paths_overlay.png"), _save(fig2, out, "curvature_profiles.png")


def _strata(df, out, strata_labels):
    st = strata_table(df)
    if st.empty:
        return None
    names = [s for s in (c[len("meta_stratum_"):] for c in STRATA) if s in set(st["stratum"])]
    fig, axes = plt.subplots(1, len(names), figsize=(4.8 * len(names), 3.8), squeeze=False)
    methods = sorted(st["method"].unique())
    for ax, name in zip(axes.flat, names, strict=True):
        g = st[st["stratum"] == name]
        order = [v for v in strata_labels(name) if v in set(g["value"])] + sorted(set(g["value"]) -
                                                                                   set(strata_labels(name)))
        x = {v: i for i, v in enumerate(order)}
        for j, m in enumerate(methods):
            gm = g[g["method"] == m]
            gm = gm.assign(_x=gm["value"].map(x)).sort_values("_x")
            dx = (j - (len(methods) - 1) / 2) * 0.08
            ax.errorbar(gm["_x"] + dx, gm["valid_pct"], yerr=[gm["valid_pct"] - gm["valid_lo"],
                                                               gm["valid_hi"] - gm["valid_pct"]],
                        color=palette.colour(m), marker="o", ms=3, lw=1, capsize=2, label=m)
        ax.set_xticks(range(len(order)), [str(v) for v in order], fontsize=8, rotation=30)
        ax.set_ylim(-3, 103)
        ax.set_xlabel(f"stratum `{name}`")
        ax.set_ylabel("valid % (95 % Wilson interval)")
        ax.grid(True, alpha=0.3)
    axes.flat[-1].legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=8, frameon=False)
    fig.suptitle("valid share against difficulty (rows the method attempted)", fontsize=10)
    fig.tight_layout()
    return _save(fig, out, "valid_by_stratum.png")


def _excess_column(df) -> tuple[pd.Series, str]:
    if "length_excess" in df and pd.to_numeric(df["length_excess"], errors="coerce").notna().any():
        return pd.to_numeric(df["length_excess"], errors="coerce"), "length excess over the reference (m)"
    return best_excess(df), "length excess over the best valid path of the scenario (m)"


def _time_vs_excess(df, out):
    v = valid_of(df)
    ex, what = _excess_column(df)
    d = df[v].assign(_ex=ex[v])
    tcol = "plan_time_first" if "plan_time_first" in d else "plan_time"
    fams = [f for f in family_names() if f in set(d["family"])] + sorted(set(d["family"]) - set(family_names()))
    if d.empty or not fams:
        return None
    cols = min(3, len(fams))
    rows_ = int(np.ceil(len(fams) / cols))
    fig, axes = plt.subplots(rows_, cols, figsize=(4.6 * cols, 3.8 * rows_), squeeze=False)
    for ax, fam in zip(axes.flat, fams, strict=False):
        g = d[d["family"] == fam]
        for m, gm in g.groupby("method_label"):
            t = gm[tcol].to_numpy(dtype=float) * 1e3
            e = gm["_ex"].to_numpy(dtype=float)
            t, e = t[np.isfinite(t)], e[np.isfinite(e)]
            if not (len(t) and len(e)):
                continue
            tq, eq = np.percentile(t, [25, 50, 75]), np.percentile(e, [25, 50, 75])
            ax.errorbar([tq[1]], [eq[1]], xerr=[[tq[1] - tq[0]], [tq[2] - tq[1]]],
                        yerr=[[eq[1] - eq[0]], [eq[2] - eq[1]]], color=palette.colour(m), marker="o", capsize=2,
                        label=f"{m} (n={len(gm)})")
        ax.set_xscale("log")
        ax.set_yscale("symlog", linthresh=0.01)
        ax.set_ylim(bottom=0.0)  # an excess is never negative
        ax.set_title(fam, fontsize=9)
        ax.set_xlabel(f"{'first' if tcol == 'plan_time_first' else 'repeated'} plan time (ms), median, IQR")
        ax.set_ylabel("excess (m), median, IQR")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    for ax in list(axes.flat)[len(fams):]:
        ax.axis("off")
    fig.suptitle(f"time against {what}, valid paths", fontsize=10)
    fig.tight_layout()
    return _save(fig, out, "time_vs_excess.png")


def _excess_ecdf(df, out, floor: float = 1e-6):
    if "length_excess" not in df:
        return None
    d = df[valid_of(df)]
    kind = d["reference_kind"] if "reference_kind" in d else pd.Series("bound", index=d.index)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4), sharey=True)
    drawn = False
    for ax, which in zip(axes, ("exact", "bound"), strict=True):
        for m, g in d[kind == which].groupby("method_label"):
            e = pd.to_numeric(g["length_excess"], errors="coerce").dropna().to_numpy()
            if not len(e):
                continue
            e = np.sort(np.maximum(e, floor))
            ax.step(e, np.arange(1, len(e) + 1) / len(e), where="post", color=palette.colour(m),
                    label=f"{m} (n={len(e)}; {int(np.sum(e <= floor))} ≤ {floor:g} m)")
            drawn = True
        ax.set_xscale("log")
        ax.set_xlabel(f"length − reference length (m; below {floor:g} m drawn at {floor:g})")
        ax.set_title("reference exact: the excess is the distance from the optimum" if which == "exact" else
                     "reference a lower bound: the excess over-states the distance from the optimum", fontsize=9)
        ax.grid(True, alpha=0.3, which="both")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=6, loc="upper left", frameon=False)
        else:
            ax.text(0.5, 0.5, "no valid path with such a reference", transform=ax.transAxes, ha="center")
    axes[0].set_ylabel("share of valid paths (ECDF)")
    if not drawn:
        plt.close(fig)
        return None
    fig.suptitle("length excess over the physical reference, valid paths", fontsize=10)
    fig.tight_layout()
    return _save(fig, out, "length_excess_ecdf.png")


def _worst_excess(df, paths, ref_paths, out):
    """Each method's valid path of largest excess over an exact reference (over a bound when the method has
    no valid path with an exact one), beside the reference witness."""
    if "length_excess" not in df:
        return None
    d = df[valid_of(df)].assign(_ex=lambda t: pd.to_numeric(t["length_excess"], errors="coerce"))
    d = d[d["_ex"].notna() & d["job_id"].isin(paths.keys())]
    if "reference_kind" in d:
        d = d.assign(_exact=(d["reference_kind"] == "exact").astype(int))
    else:
        d = d.assign(_exact=0)
    worst = d.sort_values(["_exact", "_ex"], ascending=False).groupby("method_label", sort=True).head(1)
    if worst.empty:
        return None
    worst = worst.sort_values("method_label")
    n = len(worst)
    cols = min(3, n)
    rows_ = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows_, cols, figsize=(5 * cols, 4.4 * rows_), squeeze=False)
    for ax, (_, r) in zip(axes.flat, worst.iterrows(), strict=False):
        sc = scenario_of(r)
        draw_scene(ax, sc)
        m = r["method_label"]
        p = paths[r["job_id"]]
        pts = p.sample(max(p.length / 1500.0, 1e-3))
        ax.plot(pts[:, 0], pts[:, 1], color=palette.colour(m), lw=1.3, label=f"{m}: {r['length']:.2f} m")
        ref = ref_paths.get(r["job_id"])
        if ref is not None:
            q = ref.sample(max(ref.length / 1500.0, 1e-3))
            ax.plot(q[:, 0], q[:, 1], color=palette.REFERENCE, lw=0.9, ls="-.",
                    label=f"reference witness ({ref.length:.2f} m; a feasible path, not the optimum)")
        ax.set_title(f"{m} on {sc.name}: excess {r['_ex']:.3g} m over {r['length_ref']:.2f} m "
                     f"({r.get('reference_kind', '?')})", fontsize=8)
        ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.tight_layout()
    return _save(fig, out, "worst_excess.png")


def write_figures(df: pd.DataFrame, out: FsPath, paths: dict, ref_paths: dict | None = None,
                  strata_labels=lambda stratum: ()) -> list[str]:
    """Write every figure into ``out`` from the rows ``df`` and the stored paths (job id -> Path; the
    reference witnesses ``ref_paths`` likewise); returns the file names written."""
    out = FsPath(out)
    att = attempted(df)
    names = [
        _plan_time(att, out),
        _box(att, "length_ratio", "length ratio (path / route), valid paths", "length / route length",
             "length_ratio.png", out),
        _box(att, "clearance_safety", "clearance to the safety circles, valid paths (symlog scale: linear "
             "below 0.01 m)", "clearance (m)", "clearance.png", out, scale="symlog", linthresh=0.01, bottom=-0.002),
    ]
    names += list(_overlay(att, paths, representative(att, paths), out))
    names += [_strata(att, out, strata_labels), _time_vs_excess(att, out), _excess_ecdf(att, out),
              _worst_excess(att, paths, ref_paths or {}, out)]
    return [n for n in names if n]
