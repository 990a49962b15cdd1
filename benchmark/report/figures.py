"""The report's figures (matplotlib, PNG) from the rows of a run."""

from __future__ import annotations

from pathlib import Path as FsPath

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from scenarios.families import family_names, make_scenario  # noqa: E402

__all__ = ["write_figures", "representative"]


def _labels(df):
    return sorted(df["method_label"].unique())


def _box(df, col, title, fname, out, log=False, ok_only=True):
    d = df[df["status"] == "ok"] if ok_only else df
    labels = _labels(df)
    data = [pd.to_numeric(d.loc[d["method_label"] == m, col], errors="coerce").dropna().to_numpy() for m in labels]
    if not any(len(x) for x in data):
        return None
    fig, ax = plt.subplots(figsize=(1.3 * len(labels) + 2, 4))
    ax.boxplot([x if len(x) else [np.nan] for x in data], showfliers=True)
    ax.set_xticks(range(1, len(labels) + 1), [f"{m}\n(n={len(x)})" for m, x in zip(labels, data, strict=True)],
                  fontsize=8)
    if log:
        ax.set_yscale("log")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / fname, dpi=110)
    plt.close(fig)
    return fname


def representative(df: pd.DataFrame, k: int = 6, lead: int = 3) -> list[tuple[str, int]]:
    """(family, index) of up to ``k`` scenarios with stored paths, families in registry order: up to ``lead``
    of the first family (the paper cases), then one of each other family, then more of them."""
    if "path_x" not in df:
        return []
    d = df[df["path_x"].notna()]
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


def _scenario_of(df, fam, idx):
    r = df[(df["family"] == fam) & (df["index"] == idx)].iloc[0]
    import json
    return make_scenario(fam, int(r["seed"]), idx, **json.loads(r["overrides"] or "{}"))


def _overlay(df, picks, out):
    if not picks:
        return None, None
    labels = _labels(df)
    colors = dict(zip(labels, plt.cm.tab10(np.linspace(0, 1, 10))[: len(labels)], strict=False))
    n = len(picks)
    cols = 3 if n > 2 else n
    rows_ = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows_, cols, figsize=(5 * cols, 4.2 * rows_), squeeze=False)
    fig2, axes2 = plt.subplots(rows_, cols, figsize=(5 * cols, 3.2 * rows_), squeeze=False)
    for ax, ax2, (fam, idx) in zip(axes.flat, axes2.flat, picks, strict=False):
        sc = _scenario_of(df, fam, idx)
        W = sc.waypoints
        ax.plot(W[:, 0], W[:, 1], "k--", lw=0.8, label="route")
        for o in sc.obstacles:
            ax.add_patch(plt.Circle(o.center, o.radius, color="0.6", alpha=0.6))
            ax.add_patch(plt.Circle(o.center, o.safety_radius, fill=False, ls=":", color="0.3"))
        d = df[(df["family"] == fam) & (df["index"] == idx)]
        for _, r in d.iterrows():
            m = r["method_label"]
            if r["status"] == "ok" and r["path_x"] is not None and not isinstance(r["path_x"], float):
                ax.plot(r["path_x"], r["path_y"], color=colors[m], lw=1.2, label=m)
                ax2.plot(r["path_s"], np.asarray(r["path_kappa"]) / sc.kappa_max, color=colors[m], lw=1, label=m)
            else:
                ax.plot([], [], color=colors[m], lw=1.2, ls=":", label=f"{m}: {r['status']}")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"{sc.name} (κmax={sc.kappa_max:g})", fontsize=9)
        ax.legend(fontsize=6, loc="best")
        ax2.axhline(1.0, color="r", lw=0.6, ls="--")
        ax2.axhline(-1.0, color="r", lw=0.6, ls="--")
        ax2.set_title(f"{sc.name}: κ/κmax along s (m)", fontsize=9)
        ax2.set_ylim(-2.0, 2.0)
        ax2.legend(fontsize=6, loc="best")
    for ax in list(axes.flat)[n:] + list(axes2.flat)[n:]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(out / "paths_overlay.png", dpi=110)
    fig2.tight_layout()
    fig2.savefig(out / "curvature_profiles.png", dpi=110)
    plt.close(fig)
    plt.close(fig2)
    return "paths_overlay.png", "curvature_profiles.png"


def write_figures(df: pd.DataFrame, out: FsPath) -> list[str]:
    """Write every figure into ``out``; returns the file names written."""
    out = FsPath(out)
    names = [
        _box(df, "plan_time", "plan time per job (s, median of timed calls; every status)", "plan_time_box.png",
             out, log=True, ok_only=False),
        _box(df, "length_ratio", "length ratio (path / route), ok paths", "length_ratio.png", out),
        _box(df, "clearance_safety", "min clearance to the safety circle (m), ok paths", "clearance.png", out),
    ]
    names += list(_overlay(df, representative(df), out))
    return [n for n in names if n]
