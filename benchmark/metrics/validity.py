"""Which ok paths are *valid*: those that pass the check of every metric group that decides validity
(``MetricGroup.check``; today curvature within kappa_max, outside every safety circle and obstacle, no fold,
and on the route's end poses within ``ends.END_TOLERANCE``). A method's own ``ok`` is never enough."""

from __future__ import annotations

import pandas as pd

from .registry import groups

__all__ = ["valid_mask", "invalid_reasons", "validity_rules"]


def valid_mask(df: pd.DataFrame) -> pd.Series:
    """Rows whose method said ok *and* whose path passed every deciding group's check (a missing value
    fails; a column absent from ``df`` is not checked)."""
    ok = df["status"] == "ok"
    for g in groups():
        if g.decides_validity:
            ok &= g.check.passes(df)
    return ok


def invalid_reasons(df: pd.DataFrame) -> pd.Series:
    """Per row: the ``invalid_reason`` labels of the deciding groups whose check an ok row fails, joined by
    ","; "" for valid rows and for rows that are not ok."""
    ok = df["status"] == "ok"
    out = pd.Series("", index=df.index, dtype=object)
    for g in groups():
        if g.decides_validity:
            fail = ok & ~g.check.passes(df)
            out[fail] = [f"{r},{g.invalid_reason}" if r else g.invalid_reason for r in out[fail]]
    return out


def validity_rules() -> list[tuple[str, str]]:
    """(invalid_reason, the check in words) of every deciding group, in registry order."""
    units = {c.name: c.unit for g in groups() for c in g.columns}
    return [(g.invalid_reason, g.check.describe(units)) for g in groups() if g.decides_validity]
