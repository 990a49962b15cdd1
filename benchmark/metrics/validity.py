"""Which ok paths are *valid*: those that pass every validity check of the registered metric groups
(``MetricGroup.verdicts``: curvature within kappa_max, outside every safety circle and obstacle, no fold, no
gap and no corner (at least G1), every checked route waypoint within its tolerance, and on the route's end
poses within ``ends.END_TOLERANCE``). A method's own ``ok`` is never enough, and the same rule holds for every
method.

The harness writes each row's verdict (``row_verdict``: columns ``valid`` and ``invalid_reason``) when it
grades the path; the report reads those columns (``valid_mask``, ``invalid_reasons`` recompute them from the
metric columns for a table written before they existed, or to check them).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import pandas as pd

from .registry import groups

__all__ = ["VERDICT_COLUMNS", "valid_mask", "invalid_reasons", "validity_rules", "row_verdict", "reasons"]

#: the verdict columns every row has, with their meaning
VERDICT_COLUMNS: dict[str, str] = {
    "valid": "status ok and every validity check of the metric registry passed (a missing value fails)",
    "invalid_reason": "the labels of the failed checks of an ok row, comma-joined ('' when valid or not ok)",
}


def reasons() -> list[str]:
    """Every invalid_reason label, in registry order (the order ``invalid_reason`` joins them)."""
    return [r for g in groups() for r, _ in g.verdicts]


def row_verdict(status: str, metrics: Mapping[str, Any]) -> dict[str, Any]:
    """The verdict columns of one row: ``valid`` (bool) and ``invalid_reason`` (labels of the failed checks,
    comma-joined in registry order; '' for a valid row and for a row that is not ok)."""
    if status != "ok":
        return {"valid": False, "invalid_reason": ""}
    failed = [r for g in groups() for r, check in g.verdicts if not check.row_passes(metrics)]
    return {"valid": not failed, "invalid_reason": ",".join(failed)}


def valid_mask(df: pd.DataFrame) -> pd.Series:
    """Rows whose method said ok *and* whose path passed every check (a missing value fails; a column absent
    from ``df`` is not checked), recomputed from the metric columns."""
    ok = df["status"] == "ok"
    for g in groups():
        for _, check in g.verdicts:
            ok &= check.passes(df)
    return ok


def invalid_reasons(df: pd.DataFrame) -> pd.Series:
    """Per row: the labels of the checks an ok row fails, joined by ","; "" for valid rows and for rows that
    are not ok (recomputed from the metric columns)."""
    ok = df["status"] == "ok"
    out = pd.Series("", index=df.index, dtype=object)
    for g in groups():
        for reason, check in g.verdicts:
            fail = ok & ~check.passes(df)
            out[fail] = [f"{r},{reason}" if r else reason for r in out[fail]]
    return out


def validity_rules() -> list[tuple[str, str]]:
    """(invalid_reason, the check in words) of every check, in registry order."""
    units = {c.name: c.unit for g in groups() for c in g.columns}
    return [(reason, check.describe(units)) for g in groups() for reason, check in g.verdicts]
