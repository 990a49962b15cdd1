"""``uuvbench report RUN_DIR``: ``summary.md``, CSV tables and PNG figures from ``runs.parquet``.

Tables: ``benchmark.report.tables`` (``table_methods.csv``, ``table_paired.csv``, ``table_degenerate.csv``,
``table_strata.csv``); Markdown: ``benchmark.report.markdown``; figures (PNG: plan-time box plot (log),
length-ratio and clearance distributions, every method's path on six representative scenarios, their
curvature profiles): ``benchmark.report.figures``; the tracking section: ``benchmark.report.tracking``.
Column names, units and validity: the metric registry (``benchmark.metrics.registry``). HTML:
``summary.html`` (``benchmark.report.html``) and the scenario pages (``benchmark.report.scenario_page``),
written by ``benchmark.report.pages``.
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
from .markdown import summary_md
from .tables import degenerate_table, load_runs, method_table, paired_table, strata_table

__all__ = ["write_report", "method_table", "paired_table", "degenerate_table", "strata_table", "load_runs"]


def _tracking_section(df: pd.DataFrame, out: FsPath) -> str:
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
        return str(report_section(df, out))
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


def write_report(run_dir: str | FsPath, figures: bool = True, html: bool = True, progress: bool = False,
                 replan: bool = True) -> FsPath:
    """Write the tables, figures, ``summary.md`` and (``html``) ``summary.html`` with the scenario pages of
    the report's sample (``benchmark.report.pages``; ``replan``: plan again a sample row whose path the run
    did not keep); returns the path of ``summary.md``. ``progress`` prints each stage and its time."""
    out = FsPath(run_dir)
    with stage("reading the run", enabled=progress):
        df, enc = split_rows(load_runs(out))  # encounter rows (issue 16) have their own section
        try:
            man = json.loads((out / "manifest.json").read_text())
        except (OSError, ValueError):
            man = {}
        _plugins(man)
    with stage("tables", enabled=progress):
        tables = {"methods": method_table(df), "paired": paired_table(df), "degenerate": degenerate_table(df),
                  "strata": strata_table(df)}
        for name, t in tables.items():
            t.to_csv(out / f"table_{name}.csv", index=False)
    figs = []
    if figures:
        from .figures import write_figures
        with stage("figures", enabled=progress):
            figs = write_figures(df, out)
    with stage("tracking section", enabled=progress):
        track_note = _tracking_section(df, out)
    p = out / "summary.md"
    with stage("encounter section", enabled=progress):
        enc_md = encounter_section(enc, out, man, figures)
    with stage("summary.md", enabled=progress):
        p.write_text(summary_md(df, tables, man, figs, track_note, _strata_labels) + enc_md, encoding="utf-8")
    if html:
        from .pages import write_html
        write_html(out, df, tables, man, figs, progress=progress, replan=replan)
    return p
