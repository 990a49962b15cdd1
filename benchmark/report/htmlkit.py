"""The pieces every HTML page of a report is made of: the page frame (CSS and JS inlined), data tables that
the page's script sorts and filters, the filter bar, plotly figure slots, and the shared plotly bundle.

A page carries its data as one JSON object in ``<script type="application/json" id="ub-data">``::

    {"show_prefix": "uuvbench show RUN ",
     "tables": [{"id", "columns": [{"key", "label", "unit", "type": "num"|"str", "digits", "doc",
                                    "missing", "link", "cmd", "classes"}], "rows": [[...], ...],
                 "filter": {"family": [i], "kappa": [i], "method": [i, ...]} | null, "page_size"}],
     "figures": [{"id", "data": [plotly traces, each optionally with "method_key" and "key_fields"
                                 ({filter key: index into each point's customdata}) or "keys" (values per
                                 point)], "layout": {...}}]}

``key``, ``missing``, ``link``, ``cmd`` (the scenario name that ``show_prefix`` completes) and the
``filter`` entries are indices into a row. A figure point's customdata starts with [URL or null, scenario].
``assets/report.js`` renders the tables,
sorts them on a header click (numbers numerically, missing values last) and applies the filter bar (family,
kappa_max, method) to every table row and figure point that has those keys. Plotly is read from one
``plotly.min.js`` file beside the pages (``write_plotly``: the bundle shipped inside the ``plotly`` package,
so it works offline), not inlined into each page (4.8 MB each).
"""

from __future__ import annotations

import html
import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path as FsPath
from typing import Any

import numpy as np
import pandas as pd

from . import palette

__all__ = ["Col", "table_spec", "page", "filter_bar", "figure_div", "write_plotly", "clean", "esc", "PLOTLY_FILE"]

PLOTLY_FILE = "plotly.min.js"


def esc(s: Any) -> str:
    """``s`` as HTML text (quotes escaped too, so it is safe in attributes)."""
    return html.escape(str(s), quote=True)


def clean(v: Any, digits: int | None = None) -> Any:
    """``v`` made JSON-safe: NaN/inf -> None, numpy scalars and arrays -> Python numbers and lists; floats
    rounded to ``digits`` significant digits when given."""
    if isinstance(v, Mapping):
        return {str(k): clean(x, digits) for k, x in v.items()}
    if isinstance(v, np.ndarray):
        return [clean(x, digits) for x in v.tolist()]
    if isinstance(v, list | tuple):
        return [clean(x, digits) for x in v]
    if isinstance(v, bool | np.bool_):
        return bool(v)
    if isinstance(v, int | np.integer):
        return int(v)
    if isinstance(v, float | np.floating):
        f = float(v)
        if not math.isfinite(f):
            return None
        return float(f"{f:.{digits}g}") if digits else f
    if v is None or isinstance(v, str):
        return v
    try:
        if pd.isna(v):  # pandas NA, NaT
            return None
    except (TypeError, ValueError):
        pass
    return str(v)


@dataclass(frozen=True)
class Col:
    """A table column: ``field`` of the records, its header ``label`` and ``unit``, ``type`` "num" (sorted
    numerically, printed to ``digits`` significant digits) or "str"; optional fields of the same record with
    the count of rows the statistic could not use (``missing``), the cell's link (``link``), the command
    that makes the missing page (``cmd``); ``classes``: CSS class per cell value."""

    field: str
    label: str
    unit: str = ""
    type: str = "num"
    digits: int = 3
    doc: str = ""
    missing: str | None = None
    link: str | None = None
    cmd: str | None = None
    classes: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.type not in ("num", "str"):
            raise ValueError(f"column {self.field!r}: type must be 'num' or 'str', got {self.type!r}")


def table_spec(table_id: str, records: Sequence[Mapping[str, Any]], cols: Sequence[Col],
               filters: Mapping[str, Sequence[str]] | None = None, page_size: int = 0) -> dict:
    """The JSON spec of one table (rows as arrays, fields referenced by index; see the module docstring).
    ``filters``: filter key (``family``, ``kappa``, ``method``) -> the record fields holding its values (a
    row shows when each of them is selected; a None value is no constraint). Floats keep 7 significant
    digits (the cells print at most 5)."""
    fields: list[str] = []

    def idx(name: str | None) -> int | None:
        if name is None:
            return None
        if name not in fields:
            fields.append(name)
        return fields.index(name)

    columns = []
    for c in cols:
        spec = {"key": idx(c.field), "label": c.label, "unit": c.unit, "type": c.type, "digits": c.digits,
                "doc": c.doc}
        for opt in ("missing", "link", "cmd"):
            i = idx(getattr(c, opt))
            if i is not None:
                spec[opt] = i
        if c.classes:
            spec["classes"] = dict(c.classes)
        columns.append(spec)
    filt = {k: [idx(f) for f in names] for k, names in (filters or {}).items()}
    rows = [[clean(r.get(f), 7) for f in fields] for r in records]
    return {"id": table_id, "columns": columns, "rows": rows, "page_size": int(page_size), "filter": filt or None}


def kappa_key(k: Any) -> str:
    """The filter value of a kappa_max (1/m): shortest round-trip text, so the bar and the rows agree."""
    try:
        return f"{float(k):g}"
    except (TypeError, ValueError):
        return str(k)


def filter_bar(families: Iterable[str], kappas: Iterable[Any], methods: Iterable[str]) -> str:
    """The sticky filter bar: one fieldset per key, a checkbox per value (all checked), method swatches in
    the palette's colours."""
    def fieldset(key: str, legend: str, values: list[str], swatch: bool = False) -> str:
        boxes = "".join(
            f'<label><input type="checkbox" value="{esc(v)}" checked>'
            + (f'<span class="ub-swatch" style="background:{palette.colour(v)}"></span>' if swatch else "")
            + f"{esc(v)}</label>" for v in values)
        return (f'<fieldset data-key="{key}"><legend>{esc(legend)}</legend>{boxes}'
                '<button type="button" data-all="1">all</button><button type="button" data-all="0">none</button>'
                "</fieldset>")
    ks = sorted({kappa_key(k) for k in kappas}, key=lambda s: float(s) if _is_float(s) else math.inf)
    return ('<form id="ub-filters" onsubmit="return false">'
            + fieldset("family", "family", list(dict.fromkeys(families)))
            + fieldset("kappa", "κmax (1/m)", ks)
            + fieldset("method", "method", list(dict.fromkeys(methods)), swatch=True) + "</form>")


def _is_float(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def figure_div(fig_id: str, height: int = 440) -> str:
    """A slot for a plotly figure and the message line its clicks may show."""
    return (f'<div class="ub-fig" id="{esc(fig_id)}" style="height:{int(height)}px"></div>'
            f'<div class="ub-msg" id="{esc(fig_id)}-msg"></div>')


def _asset(name: str) -> str:
    return resources.files("benchmark.report").joinpath("assets", name).read_text(encoding="utf-8")


def _json_script(data: Mapping[str, Any]) -> str:
    text = json.dumps(clean(data), separators=(",", ":"), allow_nan=False)
    # a "</script>" or "<!--" inside a string would end the element early
    text = text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
    return f'<script type="application/json" id="ub-data">{text}</script>'


def page(title: str, body: str, data: Mapping[str, Any] | None = None, plotly_src: str | None = PLOTLY_FILE,
         show_prefix: str = "uuvbench show RUN ") -> str:
    """A whole HTML document: ``body`` (HTML), the page's ``data`` (tables and figures), the inlined CSS and
    script; ``plotly_src`` is the relative URL of the shared plotly bundle (None: no figures);
    ``show_prefix`` + a scenario name is the command that makes a scenario's missing page."""
    data = {"tables": [], "figures": [], "show_prefix": show_prefix, **(data or {})}
    plotly = f'<script src="{esc(plotly_src)}" charset="utf-8"></script>' if plotly_src else ""
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{esc(title)}</title><style>{_asset('report.css')}</style>{plotly}</head>\n<body>\n"
            f"{body}\n{_json_script(data)}\n<script>{_asset('report.js')}</script>\n</body></html>\n")


def write_plotly(out_dir: str | os.PathLike) -> FsPath:
    """Copy the plotly bundle of the installed ``plotly`` package to ``out_dir/plotly.min.js`` (only when it
    differs from the file already there, so a regenerated report does not touch it)."""
    from plotly.offline import get_plotlyjs

    p = FsPath(out_dir) / PLOTLY_FILE
    text = get_plotlyjs()
    if not (p.exists() and p.stat().st_size == len(text.encode("utf-8")) and p.read_text(encoding="utf-8") == text):
        p.write_text(text, encoding="utf-8")
    return p
