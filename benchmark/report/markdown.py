"""``summary.md``: the leaderboard first (what a reader asks first: which method succeeds, how far from the best
path physics allows, how fast), what ``valid`` means, why paths were rejected, then the detailed tables of
``benchmark.report.tables``, the figures, the tracking section and the run's provenance. Units and the
validity rule come from the metric registry."""

from __future__ import annotations

import math

import pandas as pd

from benchmark.metrics.validity import validity_rules

from .leaderboard import SMALL
from .stats import share_cell

__all__ = ["summary_md", "md_table", "fmt", "route_rule"]


def fmt(v, digits: int = 3) -> str:
    """A table cell: "–" for None/NaN, floats to ``digits`` significant digits."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return str(v)


def md_table(headers: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    out += ["| " + " | ".join(str(c).replace("|", "/") for c in r) + " |" for r in rows]
    return "\n".join(out)


def _pair(a, b, digits: int = 3, scale: float = 1.0) -> str:
    if a is None or (isinstance(a, float) and math.isnan(a)):
        return "–"
    return f"{fmt(a * scale, digits)} / {fmt(b * scale, digits)}"


def _load(v) -> str:
    return " / ".join(f"{x:.2f}" for x in v) + " (1/5/15 min)" if isinstance(v, list) else "?"


def route_rule(man: dict) -> str:
    """The route-fidelity tolerance of the run, in words."""
    corridor = man.get("config", {}).get("route", {}).get("corridor", "auto")
    w = ("the scenario's largest safety radius (1/κmax without obstacles)" if corridor in ("auto", None)
         else f"{corridor} m (config `route.corridor`)")
    return ("Route fidelity: every interior route waypoint farther than R + 3/κmax from every safety circle "
            "(radius R) must be passed within cut(γ, κmax) + w + 1e-6 m, in route order, where cut is the exact "
            "distance from a corner of deflection γ to the G2CBS curve with eq. (19)'s minimum d (≈ 0.5089 "
            "tan²(γ/2)/κmax) and "
            f"w, the corridor half-width, is {w}. A path that skips a survey lane misses the lane ends by the "
            "lane spacing and is invalid.")


def _leaderboard_md(lb: pd.DataFrame, man: dict, ref_note: str) -> list[str]:
    rules = "; ".join(f"`{reason}`: {text}" for reason, text in validity_rules())
    lines = ["## Leaderboard", "",
             "One row per method and family, best valid share first. A path is **valid** when the method said ok "
             f"and it passes every check of the harness, the same for every method ({rules}). Shares are of the "
             "scenarios the method attempted (the count `n`; scenarios outside a method's declared scope are "
             "`skipped` and in no share), with their 95 % Wilson interval; every other statistic is over the "
             f"valid paths (`valid`). The excess over the physical reference is the distance from the optimum "
             f"where the reference is exact; where it is a lower bound (marked) it over-states that distance. "
             f"† marks a group of fewer than {SMALL} scenarios.", "", route_rule(man), ""]
    if ref_note:
        lines += [ref_note, ""]
    if lb.empty:
        return [*lines, "_No rows._", ""]
    has_ref = "excess_ref_median" in lb
    has_fi = "false_infeasible" in lb
    has_dep = "departure_median" in lb
    hdr = ["#", "method", "n", "valid % [95 % CI]", "valid"]
    hdr += ["false infeasible"] if has_fi else []
    hdr += ["excess over reference median / p90 (m)"] if has_ref else []
    hdr += ["excess over best valid median / p90 (m)", "clearance median (m)"]
    hdr += ["route departure median / max (m)"] if has_dep else []
    hdr += ["plan, new scenario median (ms)", "plan, repeated median / p95 (ms)", "G2 %", "skipped"]
    for (fam, kappa), block in lb.groupby(["family", "kappa_max"], sort=False):
        title = f"### {fam}" if kappa == "all" else f"#### {fam} at κmax = {kappa} 1/m (it changes the ranking)"
        rows = []
        for _, r in block.iterrows():
            cells = [str(r["rank"]), r["method"] + (" †" if r["small"] else ""), str(r["n"]),
                     share_cell(int(r["n_valid"]), int(r["n"])).rsplit(" (", 1)[0], str(r["n_valid"])]
            cells += [fmt(r["false_infeasible"])] if has_fi else []
            if has_ref:
                ref = _pair(r["excess_ref_median"], r["excess_ref_p90"])
                if ref != "–":
                    notes = [] if r["excess_ref_n"] == r["n_valid"] else [f"n={int(r['excess_ref_n'])}"]
                    ex = r.get("excess_ref_exact_pct", math.nan)
                    notes += ["bound" if ex == 0 else f"{ex:.3g} % exact"] if ex == ex and ex < 100 else []
                    ref += f" ({', '.join(notes)})" if notes else ""
                cells.append(ref)
            cells += [_pair(r["excess_best_median"], r["excess_best_p90"]), fmt(r["clearance_median"])]
            cells += [_pair(r["departure_median"], r["departure_max"])] if has_dep else []
            cells += [fmt(r["plan_first_median"] * 1e3), _pair(r["plan_median"], r["plan_p95"], scale=1e3),
                      fmt(r["g2_pct"]), str(r["skipped"])]
            rows.append(cells)
        lines += [title, "", md_table(hdr, rows), ""]
    return lines


def _reasons_md(rt: pd.DataFrame) -> list[str]:
    if rt.empty:
        return []
    labels = [c for c in rt.columns if c not in ("method", "family", "n", "ok", "valid")]
    tot = rt.groupby("method")[["n", "ok", "valid", *labels]].sum().reset_index()
    rows = [[r["method"], r["n"], r["ok"], r["valid"], *[r[c] or "" for c in labels]] for _, r in tot.iterrows()]
    return ["## Why ok paths were rejected", "",
            "Per method over all families: rows attempted, ok (the method's own verdict), valid, and how many ok "
            "paths each check rejected (a path may fail several). Per family: `table_reasons.csv`.", "",
            md_table(["method", "n", "ok", "valid", *labels], rows), ""]


def _methods_md(mt: pd.DataFrame) -> list[str]:
    lines = ["## Methods by family and κmax", "",
             "Shares in % of the rows the method attempted; `valid %` with its 95 % Wilson interval. Times, "
             "lengths and clearances over the valid rows (`valid`): plan time median and p95 of the per-job "
             "median over repeated calls, and the median first plan of a scenario (ms); length ratio = path / "
             "route length; clearance to the safety circles (median and min, m, with its n where scenarios "
             "without obstacles leave it out). `rejected` lists the ok rows each check rejected.", ""]
    if mt.empty:
        return [*lines, "_No rows._", ""]
    inv = [c for c in mt.columns if c.startswith("invalid_")]
    hdr = ["method", "family", "κmax", "n", "ok %", "valid % [95 % CI]", "valid", "infeas. %", "failed %",
           "error %", "timeout %", "crashed %", "plan median / p95 (ms)", "first plan (ms)", "length ratio",
           "clearance median / min (m)", "G2 %", "rejected", "skipped"]
    rows = []
    for _, r in mt.iterrows():
        rej = ", ".join(f"{c[len('invalid_'):]} {int(r[c])}" for c in inv if r[c])
        clear = _pair(r["clearance_median"], r["clearance_min"])
        if clear != "–" and r["clearance_n"] != r["n_valid"]:
            clear += f" (n={int(r['clearance_n'])})"
        rows.append([r["method"], r["family"], fmt(r["kappa_max"]), r["n"], fmt(r["ok_pct"]),
                     share_cell(int(r["n_valid"]), int(r["n"])).rsplit(" (", 1)[0], r["n_valid"],
                     fmt(r["infeasible_pct"]), fmt(r["failed_pct"]), fmt(r["error_pct"]), fmt(r["timeout_pct"]),
                     fmt(r.get("crashed_pct", 0.0)), _pair(r["plan_time_median"], r["plan_time_p95"], scale=1e3),
                     fmt(r["plan_time_first_median"] * 1e3), fmt(r["length_ratio_median"], 4), clear,
                     fmt(r["g2_pct"]), rej or "–", r["skipped"]])
    return [*lines, md_table(hdr, rows), ""]


def _paired_md(pt: pd.DataFrame) -> list[str]:
    if pt.empty:
        return []
    rows = [[r["family"], r["A"], r["B"], r["n_both_valid"], f"{r['A_only_valid']} / {r['B_only_valid']}",
             r["n_neither"], fmt(r["A_shorter_pct"]), fmt(r["B_shorter_pct"]), fmt(r["tie_pct"]),
             fmt(r["median_length_ratio_A_over_B"], 4)] for _, r in pt.iterrows()]
    return ["## Paired comparisons (identical scenarios, valid for both)", "",
            "Over the scenarios where both paths are valid (`n both valid`): the share where A's path is shorter "
            "than B's; ties (relative 1e-9) apart. `only A / only B valid` and `neither` count the other "
            "scenarios both attempted.", "",
            md_table(["family", "A", "B", "n both valid", "only A / only B valid", "neither", "A shorter %",
                      "B shorter %", "tie %", "median L_A/L_B"], rows), ""]


def _degenerate_md(dt: pd.DataFrame) -> list[str]:
    if dt.empty:
        return []
    cols = [c for c in dt.columns if c != "scenario"]
    rows = [[r["scenario"], *[fmt(r[c]) if not isinstance(r[c], str) else r[c] for c in cols]]
            for _, r in dt.iterrows()]
    return ["## Degenerate scenarios: each method's outcome", "",
            "Status and verdict (the failed checks of an ok path), or the method's message (shortened).", "",
            md_table(["scenario", *cols], rows), ""]


def _strata_md(stt: pd.DataFrame, strata_labels) -> list[str]:
    if stt.empty:
        return []
    out = ["## Valid share by stratum (random families)", "",
           "valid % [95 % Wilson interval] (rows attempted) per method over the strata labels: `offset` = "
           "|lateral offset| / safety radius, `end` = distance of the obstacle's foot point to the nearer end of "
           "its leg (in safety radii), `kr` = kappa_max x safety radius. Figure: `valid_by_stratum.png`.", ""]
    for stratum, g in stt.groupby("stratum", sort=False):
        labels = strata_labels(stratum)
        vals = [v for v in labels if v in set(g["value"])] + sorted(set(g["value"]) - set(labels))
        rows = []
        for m, gm in g.groupby("method"):
            cell = {r["value"]: share_cell(int(r["valid"]), int(r["n"])) for _, r in gm.iterrows()}
            rows.append([m, *[cell.get(v, "–") for v in vals]])
        out += [f"`{stratum}`:", "", md_table(["method", *vals], rows), ""]
    return out


def _provenance(df: pd.DataFrame, man: dict) -> list[str]:
    prov = man.get("provenance", {})
    return ["## Run", "",
            f"- run: `{' '.join(map(str, man.get('command', [])))}`",
            f"- status: {man.get('status', '?')}, {len(df)} rows, wall time "
            f"{fmt(man.get('wall_time', math.nan), 4)} s, backend {man.get('backend', '?')} with "
            f"{man.get('workers', '?')} workers",
            f"- seed {man.get('seed', '?')}; git {str(prov.get('git_sha', '?'))[:10]}"
            f"{' (dirty)' if prov.get('git_dirty') else ''}; {prov.get('cpu', '?')} x{prov.get('cpu_count', '?')};"
            f" load average at start {_load(prov.get('load_average'))} (the machine may be shared)",
            "- status counts: " + ", ".join(f"{k} {v}" for k, v in sorted(df["status"].value_counts().items())),
            "", "CSV tables: `table_leaderboard.csv`, `table_methods.csv`, `table_reasons.csv`, `table_paired.csv`, "
            "`table_degenerate.csv`, `table_strata.csv`; every row with every column: `runs.parquet`; every ok "
            "path exactly: `paths.parquet` (`benchmark.load_paths(run_dir)`); provenance: `manifest.json`.", ""]


def _notices(df: pd.DataFrame, man: dict) -> list[str]:
    lines = []
    unavailable = [m for m in man.get("methods", []) if m.get("error")]
    if unavailable:
        lines += ["Methods that could not be loaded (all their rows are `error`): "
                  + "; ".join(f"`{m['label']}`: {m['error']}" for m in unavailable), ""]
    for sub in man.get("config", {}).get("subsets", []):
        fams = ", ".join(f"`{f}`" for f in sub.get("families", [])) or "every family of the run"
        cap = f", the first {sub['first']} scenarios of each" if sub.get("first") is not None else ""
        lines += ["Run on a subset (config `[[subsets]]`, the run's budget, not the methods' scope): "
                  + ", ".join(f"`{m}`" for m in sub["methods"]) + f" on {fams}{cap}. Their groups count only "
                  "the scenarios they ran; paired comparisons use the scenarios both methods ran.", ""]
    if "status" in df and (df["status"] == "skipped").any():
        sk = df[df["status"] == "skipped"].groupby(["method_label", "family"]).size()
        lines += ["Declined by the method's declared scope (status `skipped`, in no share): "
                  + "; ".join(f"`{m}` on {n} `{f}` scenarios" for (m, f), n in sk.items()), ""]
    return lines


def summary_md(df: pd.DataFrame, tables: dict[str, pd.DataFrame], man: dict, figs: list[str], track_note: str,
               strata_labels=lambda stratum: (), ref_note: str = "") -> str:
    """The whole ``summary.md``. ``tables``: ``leaderboard``, ``methods``, ``reasons``, ``paired``,
    ``degenerate``, ``strata`` frames; ``strata_labels(stratum)``: the ordered bin labels of a stratum (for the
    column order); ``ref_note``: the check of the valid paths against the physical reference, in words."""
    n_sc = df[["family", "index", "replicate"]].drop_duplicates().shape[0] if len(df) else 0
    lines = ["# uuvbench run summary", "",
             f"{df['method_label'].nunique() if len(df) else 0} methods on {n_sc} scenarios "
             f"({df['family'].nunique() if len(df) else 0} families), {len(df)} rows; run status "
             f"{man.get('status', '?')}. Provenance at the end.", ""]
    lines += _notices(df, man)
    lines += _leaderboard_md(tables["leaderboard"], man, ref_note)
    lines += _reasons_md(tables["reasons"])
    lines += _methods_md(tables["methods"])
    lines += _paired_md(tables["paired"])
    lines += _degenerate_md(tables["degenerate"])
    lines += _strata_md(tables["strata"], strata_labels)
    if figs:
        lines += ["## Figures", ""] + [f"![{n}]({n})" for n in figs] + [""]
    # the tracking section (benchmark.report.tracking) brings its own heading
    lines += ([track_note, ""] if track_note.lstrip().startswith("#") else ["## Tracking", "", track_note, ""])
    lines += _provenance(df, man)
    return "\n".join(lines)
