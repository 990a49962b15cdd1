"""``uuvbench report RUN_DIR``: ``summary.md``, CSV tables and PNG figures from the run directory only:
``runs.parquet``, the exact paths of ``paths.parquet`` (``benchmark.load_paths``) and ``manifest.json``. Nothing
is re-planned, so the report of a run is the same every time it is written.

Leaderboard: ``benchmark.report.leaderboard`` (``table_leaderboard.csv``, the top of the summary); detailed
tables: ``benchmark.report.tables`` (``table_methods.csv``, ``table_reasons.csv``, ``table_paired.csv``,
``table_degenerate.csv``, ``table_strata.csv``); Markdown: ``benchmark.report.markdown``; figures:
``benchmark.report.figures``; the tracking section: ``benchmark.report.tracking``; one colour per method:
``benchmark.report.palette``. Column names, units and validity: the metric registry
(``benchmark.metrics.registry``). Statistics: ``benchmark.report.stats`` (success = valid; lengths, times and
clearances over valid rows; skipped rows in no share). HTML: ``summary.html`` (``benchmark.report.html``) and
the scenario pages (``benchmark.report.scenario_page``), written by ``benchmark.report.pages``.
The encounter section (rows of kind ``encounter``, issue 16; the plan tables, figures and HTML pages leave
them out): ``benchmark.report.encounter``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path as FsPath

import pandas as pd

from benchmark.harness.progress import stage
from benchmark.plugins import import_modules

from .encounter import encounter_section, split_rows
from .leaderboard import leaderboard
from .markdown import summary_md
from .stats import REFERENCE_TOL, shorter_than_reference
from .tables import degenerate_table, load_runs, method_table, paired_table, reasons_table, strata_table

__all__ = ["write_report", "method_table", "paired_table", "degenerate_table", "strata_table", "reasons_table",
           "leaderboard", "load_runs", "reference_check", "TABLES"]

#: the CSV tables ``write_report`` writes (``table_<name>.csv``), in order
TABLES = ("leaderboard", "methods", "reasons", "paired", "degenerate", "strata")


def _tracking_section(df: pd.DataFrame, out: FsPath, paths: dict) -> str:
    track_cols = [c for c in df.columns if c.startswith("track_") and c not in ("track_error", "track_time")]
    if not track_cols:
        if "track_error" in df and df["track_error"].notna().any():
            errs = df["track_error"].dropna()
            errs = errs[errs != ""]
            if len(errs):
                return f"Tracking was requested but produced no values: {errs.iloc[0]}"
        return "No tracking columns in this run (tracking off)."
    from .tracking import report_section

    try:
        return str(report_section(df, out, paths))
    except Exception as e:  # noqa: BLE001 - a failing section must not lose the rest of the report
        return f"The tracking section failed: {type(e).__name__}: {e}"


def _strata_labels(stratum: str) -> tuple:
    from scenarios.families import STRATA_BINS

    return tuple(STRATA_BINS.get(stratum, ((), ()))[1])


def _plugins(man: dict) -> None:
    """Import the run's plugin modules (its config's ``imports``): the report then knows the metric groups
    and families they register. One that no longer imports is reported as a warning, not a failure."""
    cfg = man.get("config", {})
    try:
        import_modules(cfg.get("imports", []), cfg.get("python_path", []))
    except Exception as e:  # noqa: BLE001 - the run's rows are still there to report
        print(f"uuvbench: warning: the run's plugin modules do not import ({type(e).__name__}: {e}); "
              "their families are left out of the figures", file=sys.stderr)


def _paths(out: FsPath, role: str) -> dict:
    from benchmark.harness.pathstore import load_paths

    try:
        return load_paths(out, role)
    except FileNotFoundError:
        return {}  # a run made before the path store existed: figures that need paths are left out


def reference_check(df: pd.DataFrame) -> tuple[int, pd.DataFrame]:
    """(valid rows with a finite reference, those of them shorter than the reference by more than
    ``REFERENCE_TOL`` m): the reference is a lower bound on every valid path, so the second must be empty."""
    return shorter_than_reference(df)


def _reference_note(df: pd.DataFrame) -> str:
    if "length_ref" not in df:
        return ""
    n, bad = reference_check(df)
    text = (f"Physical reference: {len(bad)} of the {n} valid paths with a finite reference are shorter than it "
            f"(by more than {REFERENCE_TOL:g} m); the reference is a lower bound on every valid path, so this "
            "must be 0.")
    if len(bad):
        worst = bad.assign(_d=bad["length_ref"] - bad["length"]).sort_values("_d", ascending=False).iloc[0]
        text += (f" **Check failed**: e.g. `{worst['method_label']}` on `{worst['scenario']}`, "
                 f"{worst['length']:.6f} m against {worst['length_ref']:.6f} m.")
    return text


def write_report(run_dir: str | FsPath, figures: bool = True, html: bool = True, progress: bool = False,
                 replan: bool = False) -> FsPath:
    """Write the tables, figures, ``summary.md`` and (``html``) ``summary.html`` with the scenario pages of
    the report's sample (``benchmark.report.pages``) from the run directory only; returns the path of
    ``summary.md``. ``replan``: plan again a sample row whose path the run did not store (a run made before
    the path store; off by default: the report reads the run). ``progress`` prints each stage and its time."""
    out = FsPath(run_dir)
    with stage("reading the run", enabled=progress):
        df, enc = split_rows(load_runs(out))  # encounter rows (issue 16) have their own section
        try:
            man = json.loads((out / "manifest.json").read_text())
        except (OSError, ValueError):
            man = {}
        _plugins(man)
        paths = _paths(out, "method")
    with stage("tables", enabled=progress):
        tables = {"leaderboard": leaderboard(df), "methods": method_table(df), "reasons": reasons_table(df),
                  "paired": paired_table(df), "degenerate": degenerate_table(df), "strata": strata_table(df)}
        for name in TABLES:
            tables[name].to_csv(out / f"table_{name}.csv", index=False)
    figs = []
    if figures:
        from .figures import write_figures
        with stage("figures", enabled=progress):
            figs = write_figures(df, out, paths, _paths(out, "reference"), _strata_labels)
    with stage("tracking section", enabled=progress):
        track_note = _tracking_section(df, out, paths)
    p = out / "summary.md"
    with stage("encounter section", enabled=progress):
        enc_md = encounter_section(enc, out, man, figures)
    with stage("summary.md", enabled=progress):
        p.write_text(summary_md(df, tables, man, figs, track_note, _strata_labels, _reference_note(df)) + enc_md,
                     encoding="utf-8")
    if html:
        from .pages import write_html
        write_html(out, df, tables, man, figs, progress=progress, replan=replan)
    return p
