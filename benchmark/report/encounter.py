"""The report's encounter section (issue 16): which method avoids an obstacle first seen at sonar range D,
flown by the vehicle, and how short may D be.

Reads the rows of kind ``encounter`` (``row_kind``; written by ``benchmark.harness.encounter_jobs``), one per
(method, scenario, D). Every statistic is over the rows that are not ``skipped`` (a method declining a
scenario is counted apart), with its n: a row *succeeds* when it was flown (status ``ok``) and its ``success``
is true (the mission finished within its time limit and the track never entered a physical circle); the
safety-circle version reads ``success_safety``. Rows that could not be flown (``failed``: no initial path,
``error``, ``timeout``) count as failures. Intervals: 95 % Wilson score intervals
(``benchmark.sim.encounter_metrics.wilson_interval``); required detection range: the shortest D of the run at
which the share is >= 95 % there and at every longer D (``required_range``).

* ``success_table`` -> ``table_encounter_success.csv``: per family, method and D: n, skipped, successes, share
  and interval, for both criteria.
* ``required_table`` -> ``table_encounter_required.csv``: per family and method: the required D of both
  criteria, with the successes / n and the interval at that D (at the longest D when none reaches 95 %).
* Figures: ``encounter_success.png`` (success against D with intervals, per family, both criteria) and
  ``encounter_case_<case>.png`` per paper case (rows with ``meta_case``): each method re-flown at one D (the
  shortest D at which the most methods succeeded on that case; the longest when none did) from the row's own
  parameters, drawn with ``benchmark.sim.encounter_plot.plot_encounter``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from benchmark.sim.encounter_metrics import required_range, wilson_interval

from .markdown import md_table

__all__ = ["ROW_KIND", "is_encounter", "split_rows", "success_table", "required_table", "tracking_table",
           "paired_table", "case_ranges", "success_figure", "case_figure", "encounter_section"]

#: ``row_kind`` of an encounter row
ROW_KIND = "encounter"
#: the share a method must reach for the required detection range
LEVEL = 0.95
_CRITERIA = (("success", "track clear of the obstacle"), ("success_safety", "track clear of the safety circle"))


def is_encounter(df: pd.DataFrame) -> pd.Series:
    """Rows of kind ``encounter`` (False everywhere for a run without the column)."""
    if "row_kind" not in df:
        return pd.Series(False, index=df.index)
    return df["row_kind"] == ROW_KIND


def split_rows(df: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(plan rows, encounter rows) of a run's table."""
    m = is_encounter(df)
    return df[~m], df[m]


def _families(enc: pd.DataFrame) -> list[str]:
    """The run's encounter families, in the Family registry's order (unregistered ones after, sorted)."""
    from scenarios.families import family_names

    present = set(enc["family"])
    order = [f for f in family_names() if f in present]
    return order + sorted(present - set(order))


def _passed(g: pd.DataFrame, column: str) -> np.ndarray:
    ok = (g["status"] == "ok").to_numpy()
    return ok & g[column].fillna(False).astype(bool).to_numpy()


def success_table(enc: pd.DataFrame) -> pd.DataFrame:
    """Per family, method label and D: n (rows not skipped), skipped, and per criterion the successes, share
    and 95 % Wilson interval (columns ``successes``/``share``/``low``/``high`` and ``safety_*``)."""
    rows = []
    for (fam, label, D), g_all in enc.groupby(["family", "method_label", "sonar_range"], sort=True):
        skipped = g_all["status"] == "skipped"
        g = g_all[~skipped]
        r = {"family": fam, "method": label, "sonar_range": float(D), "n": len(g), "skipped": int(skipped.sum())}
        for column, _ in _CRITERIA:
            pre = "" if column == "success" else "safety_"
            k = int(_passed(g, column).sum()) if len(g) else 0
            lo, hi = wilson_interval(k, len(g))
            r.update({f"{pre}successes": k, f"{pre}share": k / len(g) if len(g) else math.nan,
                      f"{pre}low": lo, f"{pre}high": hi})
        rows.append(r)
    return pd.DataFrame(rows)


def required_table(st: pd.DataFrame, level: float = LEVEL) -> pd.DataFrame:
    """Per family and method: ``required`` / ``safety_required`` (m; inf when the longest D does not reach
    ``level``) and the successes, n and interval at that D (the longest D when inf)."""
    rows = []
    for (fam, label), g in st.groupby(["family", "method"], sort=True):
        r = {"family": fam, "method": label, "n": int(g["n"].max()), "skipped": int(g["skipped"].max())}
        for column, _ in _CRITERIA:
            pre = "" if column == "success" else "safety_"
            recs = [{"method": label, "sonar_range": D, "share": s}
                    for D, s in zip(g["sonar_range"], g[f"{pre}share"], strict=True)]
            req = required_range(recs, level)[label]
            at = g[g["sonar_range"] == (g["sonar_range"].max() if math.isinf(req) else req)].iloc[0]
            r.update({f"{pre}required": req, f"{pre}at_range": float(at["sonar_range"]),
                      f"{pre}at_successes": int(at[f"{pre}successes"]), f"{pre}at_n": int(at["n"]),
                      f"{pre}at_low": float(at[f"{pre}low"]), f"{pre}at_high": float(at[f"{pre}high"])})
        rows.append(r)
    return pd.DataFrame(rows)


def _cell(k: int, n: int, lo: float, hi: float) -> str:
    return f"{k}/{n} ({100 * lo:.0f}–{100 * hi:.0f} %)" if n else "– (0 rows)"


def _required_cell(r: Mapping, pre: str) -> str:
    req = r[f"{pre}required"]
    head = f"> {r[f'{pre}at_range']:g} m" if math.isinf(req) else f"{req:g} m"
    return f"{head}: {_cell(r[f'{pre}at_successes'], r[f'{pre}at_n'], r[f'{pre}at_low'], r[f'{pre}at_high'])}"


def _continuity(man: Mapping) -> dict[str, str]:
    return {m.get("label", ""): str(m.get("capabilities", {}).get("continuity", "?")) for m in man.get("methods", [])}


def _successes(enc: pd.DataFrame) -> pd.DataFrame:
    return enc[(enc["status"] == "ok") & enc["success"].fillna(False).astype(bool)]


def tracking_table(enc: pd.DataFrame) -> pd.DataFrame:
    """Track errors per method over its own successful encounters (n each; not paired: see ``paired_table``)."""
    ok = _successes(enc)
    rows = []
    for label in sorted(enc["method_label"].unique()):
        g = ok[ok["method_label"] == label]
        rows.append({"method": label, "n": len(g),
                     "max_cte_median": float(g["max_cte"].median()) if len(g) else math.nan,
                     "max_cte_p90": float(g["max_cte"].quantile(0.9)) if len(g) else math.nan,
                     "rms_cte_median": float(g["rms_cte"].median()) if len(g) else math.nan,
                     "rudder_saturation_mean": float(g["rudder_saturation"].mean()) if len(g) else math.nan,
                     "extra_distance_median": float(g["extra_distance"].median()) if len(g) else math.nan})
    return pd.DataFrame(rows)


def paired_table(enc: pd.DataFrame, continuity: Mapping[str, str]) -> pd.DataFrame:
    """G2 against G1 tracking (the seed paper's premise): for each method promising G2 and each promising G1
    (``continuity``: label -> class), over the encounters (family, scenario, replicate, D) both flew with
    success and at least one replan: n, the median of the G2 method's max and RMS cross-track errors minus the
    G1 method's (m), and the share of encounters where the G2 path was tracked more closely."""
    ok = _successes(enc)
    ok = ok[ok["n_replans"] >= 1]
    key = ["family", "scenario", "replicate", "sonar_range"]
    wide = ok.pivot_table(index=key, columns="method_label", values=["max_cte", "rms_cte"], aggfunc="first")
    labels = set(ok["method_label"])
    rows = []
    for a in sorted(m for m in labels if continuity.get(m) == "G2"):
        for b in sorted(m for m in labels if continuity.get(m) in ("G1", "G0")):
            both = wide["max_cte"][[a, b]].dropna().index
            dmax = (wide["max_cte"][a] - wide["max_cte"][b]).loc[both]
            drms = (wide["rms_cte"][a] - wide["rms_cte"][b]).loc[both]
            n = len(both)
            rows.append({"G2": a, "G1": b, "n": n, "d_max_cte_median": float(dmax.median()) if n else math.nan,
                         "G2_smaller_max_pct": 100.0 * float((dmax < 0).mean()) if n else math.nan,
                         "d_rms_cte_median": float(drms.median()) if n else math.nan,
                         "G2_smaller_rms_pct": 100.0 * float((drms < 0).mean()) if n else math.nan})
    return pd.DataFrame(rows)


def case_ranges(enc: pd.DataFrame) -> dict[str, tuple[float, int]]:
    """Per paper case (rows with ``meta_case``): (D, successes there) with D the shortest range at which the
    most methods succeeded, or the longest range when none succeeded at any."""
    if "meta_case" not in enc:
        return {}
    out = {}
    d = enc[enc["meta_case"].notna()]
    for case, g in d.groupby("meta_case", sort=True):
        wins = g.assign(win=_passed(g, "success")).groupby("sonar_range")["win"].sum()
        best = int(wins.max())
        out[str(case)] = (float(wins[wins == best].index.min() if best else wins.index.max()), best)
    return out


def _fmt(v: float, digits: int = 3) -> str:
    return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}g}"


def _setting(enc: pd.DataFrame) -> str:
    """The run's encounter settings in words (from the first row's parameters: a run has one setting)."""
    from benchmark.harness.encounter_jobs import ENCOUNTER_KEYS

    p = json.loads(enc["encounter_params"].iloc[0])
    ranges = ", ".join(f"{D:g}" for D in sorted(enc["sonar_range"].unique()))
    flown = "the method's own route plan" if p.get("initial") == "method" else "the G2CBS-smoothed route"
    extra = {k: v for k, v in p.items() if k not in ENCOUNTER_KEYS and k != "sonar_range"}
    track = ("; tracking parameters " + ", ".join(f"{k} = {v}" for k, v in sorted(extra.items()))) if extra else ""
    return (f"Sonar ranges D = {ranges} m, half-angle ±{p['sonar_half_angle_deg']:g}°, a ping every "
            f"{p['ping_period']:g} s, noise σ = {p['sigma']:g} m (seed {p['noise_seed']}); planning latency "
            f"{p['latency']:g} s ({p['latency_mode']}); a failed plan holds the course and is retried every "
            f"{p['retry_period']:g} s, at most {p['max_plans']} plans; before any detection the vehicle flies "
            f"{flown}{track}.")


def _required_md(enc: pd.DataFrame, st: pd.DataFrame, rq: pd.DataFrame, man: Mapping) -> list[str]:
    cont = _continuity(man)
    counts = enc["status"].value_counts()
    lines = ["## Encounter: required detection range", "",
             "Each (method, scenario) is flown by the vehicle through the sonar encounter at every sonar range D: "
             "the vehicle knows no obstacle, the sonar first sees it at range D, the method replans from the "
             "point reached after the planning latency, the vehicle switches to the new path. Success: the mission "
             "finishes within its time limit and the *track* never enters an obstacle's physical circle (second "
             "column: never enters its safety circle). Required D: the shortest D of this run at which the "
             f"method succeeds in ≥ {100 * LEVEL:.0f} % of the family's scenarios, there and at every longer D "
             "(`> D` when even the longest does not reach it); the cell gives successes / n at that D with the "
             "95 % Wilson interval. n counts the rows that are not skipped (a method declining a scenario is "
             "counted apart); rows that could not be flown count as failures.", "",
             _setting(enc), "",
             f"Encounter rows: {len(enc)} (" + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) + ").", ""]
    order = {f: i for i, f in enumerate(_families(enc))}
    rq = rq.assign(o=rq["family"].map(order)).sort_values(["o", "required", "safety_required", "method"])
    rows = [[r["family"], r["method"], cont.get(r["method"], "?"), r["n"], r["skipped"], _required_cell(r, ""),
             _required_cell(r, "safety_")] for _, r in rq.iterrows()]
    lines += [md_table(["family", "method", "class", "n", "skipped", "required D: track clear of the obstacle",
                        "required D: clear of the safety circle"], rows), ""]
    for fam in _families(enc):
        g = st[st["family"] == fam]
        ranges = sorted(g["sonar_range"].unique())
        cells = []
        for label, gm in g.groupby("method", sort=True):
            by = {r["sonar_range"]: _cell(r["successes"], r["n"], r["low"], r["high"]) for _, r in gm.iterrows()}
            cells.append([label, *[by.get(D, "–") for D in ranges]])
        lines += [f"Success against D, `{fam}` (track clear of the obstacle; successes / n, 95 % interval):", "",
                  md_table(["method", *[f"D = {D:g} m" for D in ranges]], cells), ""]
    return lines


def _tracking_md(enc: pd.DataFrame, man: Mapping) -> list[str]:
    tt = tracking_table(enc)
    if tt.empty:
        return []
    cont = _continuity(man)
    rows = [[r["method"], cont.get(r["method"], "?"), r["n"], _fmt(r["max_cte_median"]), _fmt(r["max_cte_p90"]),
             _fmt(r["rms_cte_median"]), _fmt(r["rudder_saturation_mean"]), _fmt(r["extra_distance_median"])]
            for _, r in tt.iterrows()]
    lines = ["Track errors on each method's successful encounters (n each, every family and D): distance from the "
             "vehicle to the path it follows (m), share of control samples with the rudder command past its "
             "limit, flown distance minus the route's (m).", "",
             md_table(["method", "class", "n", "max cross-track median (m)", "max cross-track p90 (m)",
                       "RMS cross-track median (m)", "rudder saturated (mean share)", "extra distance median (m)"],
                      rows), ""]
    pt = paired_table(enc, cont)
    if pt.empty:
        return lines
    rows = [[r["G2"], r["G1"], r["n"], _fmt(r["d_max_cte_median"]), _fmt(r["G2_smaller_max_pct"]),
             _fmt(r["d_rms_cte_median"]), _fmt(r["G2_smaller_rms_pct"])] for _, r in pt.iterrows()]
    return [*lines, "Does a G2 path track better than a G1 one? Paired over the encounters both methods flew with "
            "success and at least one replan (the class is the method's declared continuity): median of the G2 "
            "method's error minus the G1 method's (m; negative: the G2 path was tracked more closely) and the "
            "share of encounters where the G2 path's error was the smaller.", "",
            md_table(["G2 method", "G1 method", "n", "Δ max cross-track median (m)", "G2 smaller (max) %",
                      "Δ RMS cross-track median (m)", "G2 smaller (RMS) %"], rows), ""]


def _labels_colours(labels) -> dict[str, tuple]:
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    return {m: cmap(i % 10) for i, m in enumerate(sorted(labels))}


def success_figure(st: pd.DataFrame, families: list[str], out: FsPath) -> str | None:
    """``encounter_success.png``: success share against D with 95 % intervals, per family (columns) and
    criterion (rows), one line per method."""
    if st.empty:
        return None
    from matplotlib.figure import Figure

    colours = _labels_colours(st["method"].unique())
    fig = Figure(figsize=(4.6 * len(families) + 1.8, 7.2), layout="constrained")
    axes = fig.subplots(2, len(families), squeeze=False)
    labels = sorted(colours)
    for j, fam in enumerate(families):
        g = st[st["family"] == fam]
        for i, (column, title) in enumerate(_CRITERIA):
            pre = "" if column == "success" else "safety_"
            ax = axes[i][j]
            for k, label in enumerate(labels):
                gm = g[(g["method"] == label) & (g["n"] > 0)].sort_values("sonar_range")
                if gm.empty:
                    continue
                x = gm["sonar_range"].to_numpy() * (1.0 + 0.012 * (k - (len(labels) - 1) / 2))
                y = gm[f"{pre}share"].to_numpy()
                # Wilson's bound at k = n or k = 0 may miss the share by an ulp: never a negative bar
                err = np.clip(np.vstack([y - gm[f"{pre}low"].to_numpy(), gm[f"{pre}high"].to_numpy() - y]), 0, None)
                ax.errorbar(x, y, yerr=err, color=colours[label], marker="o", ms=3, lw=1.1, capsize=2,
                            label=label)
            ax.axhline(LEVEL, color="0.4", ls=":", lw=0.8)
            ax.set_xscale("log")
            ticks = sorted(g["sonar_range"].unique())
            ax.set_xticks(ticks, [f"{D:g}" for D in ticks])
            ax.minorticks_off()
            ax.set_ylim(-0.03, 1.03)
            ax.set_xlabel("sonar range D (m)")
            ax.set_ylabel("success share")
            n = int(g["n"].max()) if len(g) else 0
            ax.set_title(f"{fam} (n ≤ {n} per method): {title}", fontsize=9)
            ax.grid(True, alpha=0.3)
    axes[0][-1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.savefig(out / "encounter_success.png", dpi=110)
    return "encounter_success.png"


def _refly(row: pd.Series, cache: dict):
    """The encounter of ``row`` flown again from its own parameters (method, scenario, encounter)."""
    from benchmark.sim.encounter import EncounterParams, simulate_encounter
    from methods import get_method
    from scenarios.families import make_scenario

    key = (row["method"], row["method_params"])
    if key not in cache:
        cache[key] = get_method(row["method"], **json.loads(row["method_params"] or "{}"))
    sc = make_scenario(row["family"], int(row["seed"]), int(row["index"]), **json.loads(row["overrides"] or "{}"))
    return simulate_encounter(cache[key], sc, EncounterParams.from_params(json.loads(row["encounter_params"])))


def case_figure(enc: pd.DataFrame, case: str, D: float, out: FsPath, cache: dict) -> tuple[str, int]:
    """``encounter_case_<case>.png``: every method's encounter of paper case ``case`` at range ``D`` (m), re-flown
    from the rows; returns the file name and the number of panels whose outcome differs from the row's."""
    from matplotlib.figure import Figure

    from benchmark.sim.encounter_plot import plot_encounter

    g = enc[(enc["meta_case"] == case) & (enc["sonar_range"] == D)].sort_values("method_label")
    cols = min(3, len(g))
    nrows = math.ceil(len(g) / cols)
    fig = Figure(figsize=(5.2 * cols, 4.4 * nrows + 0.8), layout="constrained")
    axes = fig.subplots(nrows, cols, squeeze=False).ravel()
    differ = 0
    for ax, (_, row) in zip(axes, g.iterrows(), strict=False):
        if row["status"] != "ok":
            ax.set_title(f"{row['method_label']}: {row['status']}", fontsize=9)
            ax.text(0.5, 0.5, str(row["message"])[:80], ha="center", va="center", fontsize=7, wrap=True,
                    transform=ax.transAxes)
            ax.axis("off")
            continue
        try:
            res = _refly(row, cache)
        except Exception as e:  # noqa: BLE001 - one panel must not lose the figure
            ax.set_title(f"{row['method_label']}: could not be re-flown ({type(e).__name__})", fontsize=9)
            ax.axis("off")
            continue
        same = bool(res.row["success"]) == bool(row["success"]) and res.row["n_plans"] == row["n_plans"]
        differ += not same
        verdict = "success" if res.row["success"] else ("collision" if res.row["collision"] else "not finished")
        plot_encounter(res, ax=ax, title=f"{row['method_label']}: {verdict}, {res.row['n_plans']} plan(s)"
                       + ("" if same else " (differs from the run's row)"))
        if ax is not axes[0] and ax.get_legend() is not None:
            ax.get_legend().remove()
    for ax in axes[len(g):]:
        ax.axis("off")
    fig.suptitle(f"{case} scaled to the vehicle ({g['scenario'].iloc[0]}), sonar range D = {D:g} m", fontsize=10)
    name = f"encounter_case_{case}.png"
    fig.savefig(out / name, dpi=100)
    return name, differ


def _figures(enc: pd.DataFrame, st: pd.DataFrame, out: FsPath) -> list[str]:
    lines = []
    try:
        name = success_figure(st, _families(enc), out)
    except Exception as e:  # noqa: BLE001 - a failing figure must not lose the report
        name = None
        lines += [f"The success-against-D figure failed: {type(e).__name__}: {e}", ""]
    if name:
        lines += ["Success against D with 95 % Wilson intervals (top: track clear of the obstacle; bottom: of the "
                  "safety circle; dotted: 95 %):", "", f"![{name}]({name})", ""]
    cache: dict = {}
    for case, (D, wins) in case_ranges(enc).items():
        why = ("the shortest D at which the most methods succeeded on it" if wins else
               "no method succeeded on it at any D: the longest D")
        try:
            fname, differ = case_figure(enc, case, D, out, cache)
        except Exception as e:  # noqa: BLE001 - a failing figure must not lose the report
            lines += [f"The figure of {case} failed: {type(e).__name__}: {e}", ""]
            continue
        note = "" if not differ else f" ({differ} panel(s) re-flown with another outcome than the run's row)"
        lines += [f"{case} at D = {D:g} m ({why}): route, sonar sector at detection, the path flown before it, the "
                  f"replanned path(s), the flown track{note}.",
                  "", f"![{fname}]({fname})", ""]
    return lines


def encounter_section(enc: pd.DataFrame, out: str | FsPath, man: Mapping | None = None,
                      figures: bool = True) -> str:
    """The encounter section of ``summary.md`` (Markdown, "" when there are no encounter rows); writes its
    CSV tables and, with ``figures``, its PNG figures into ``out``."""
    if enc is None or enc.empty:
        return ""
    try:
        return _section(enc, FsPath(out), man or {}, figures)
    except Exception as e:  # noqa: BLE001 - a failing section must not lose the rest of the report
        return f"## Encounter: required detection range\n\nThe encounter section failed: {type(e).__name__}: {e}\n"


def _section(enc: pd.DataFrame, out: FsPath, man: Mapping, figures: bool) -> str:
    st = success_table(enc)
    rq = required_table(st)
    st.to_csv(out / "table_encounter_success.csv", index=False)
    rq.to_csv(out / "table_encounter_required.csv", index=False)
    lines = _required_md(enc, st, rq, man)
    lines += _tracking_md(enc, man)
    if figures:
        lines += _figures(enc, st, out)
    lines += ["Encounter tables: `table_encounter_required.csv`, `table_encounter_success.csv`; every encounter "
              "row (`row_kind = encounter`) in `runs.parquet`.", ""]
    return "\n".join(lines)
