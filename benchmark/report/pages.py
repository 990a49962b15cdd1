"""The HTML part of ``uuvbench report``: ``plotly.min.js``, the scenario pages of the declared sample and
``summary.html``, in that order (the summary links the pages it knows exist), and ``uuvbench show``."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path as FsPath

import pandas as pd

from benchmark.harness.progress import Progress, stage

from .encounter import split_rows
from .html import summary_html
from .htmlkit import write_plotly
from .scenario_page import PAGE_DIR, find_scenario, page_slugs, sample, stored_paths, write_scenario_page
from .tables import load_runs

__all__ = ["write_html", "show"]


def write_html(out: str | FsPath, df: pd.DataFrame, tables: Mapping[str, pd.DataFrame], man: dict,
               figs: list[str], progress: bool = False, replan: bool = True) -> FsPath:
    """Write the sample's scenario pages and ``summary.html`` into the run directory ``out``; returns the
    summary's path. Pages already in ``out/scenarios`` (from ``uuvbench show``) are linked too."""
    out = FsPath(out)
    write_plotly(out)
    slugs = page_slugs(df)
    picks = sample(df)
    store = stored_paths(out) if picks else {}
    refs = stored_paths(out, "reference") if picks else {}
    pages: dict[str, list[str]] = {}
    with Progress(len(picks), "uuvbench report: scenario pages", unit="page", enabled=progress) as bar:
        for fam, idx, why in picks:
            slug = slugs[(fam, idx)]
            write_scenario_page(out, df, fam, idx, slug=slug, replan=replan, why=why, store=store, refs=refs)
            pages[slug] = why
            bar.update()
    for f in sorted((out / PAGE_DIR).glob("*.html")) if (out / PAGE_DIR).is_dir() else []:
        pages.setdefault(f.stem, ["made by uuvbench show"])
    known = set(slugs.values())
    pages = {k: v for k, v in pages.items() if k in known}
    p = out / "summary.html"
    with stage("summary.html", enabled=progress):
        p.write_text(summary_html(df, tables, man, str(out), pages, figs), encoding="utf-8")
    return p


def show(run_dir: str | FsPath, scenario: str, replicate: int | None = None, replan: bool = True) -> FsPath:
    """``uuvbench show RUN SCENARIO``: write the scenario's page into ``RUN/scenarios/``; returns its path."""
    run_dir = FsPath(run_dir)
    df = split_rows(load_runs(run_dir))[0]  # a scenario page shows plans; encounter rows have their own section
    fam, idx = find_scenario(df, scenario)
    return write_scenario_page(run_dir, df, fam, idx, replicate=replicate, replan=replan,
                               why=["made by uuvbench show"])
