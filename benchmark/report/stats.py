"""The statistics every table shares: which rows count, shares with Wilson intervals, quantiles that say
what they were computed from.

Rules (issue 13): a row counts for a method when the method attempted the scenario (status not ``skipped``;
skipped rows are counted apart and are in no share); success is ``valid`` (the row's verdict from the
harness, recomputed from the metric columns for a table written before the verdict existed); every length,
clearance and time statistic is over valid rows only; a paired comparison is over the scenarios valid for both.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from benchmark.metrics.validity import valid_mask

__all__ = ["Z95", "SCENARIO_KEY", "REFERENCE_TOL", "wilson", "attempted", "valid_of", "quantile", "best_excess",
           "share_cell", "shorter_than_reference"]

#: the normal quantile of a two-sided 95 % interval
Z95 = 1.959963984540054
#: the columns that identify a scenario within a run (the run has one base seed)
SCENARIO_KEY = ["family", "index", "replicate"]


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval (lower, upper) of a share k / n, as fractions in [0, 1]; (nan, nan) for n = 0.

    Centre (k + z^2/2) / (n + z^2), half-width z sqrt(k (n - k) / n + z^2 / 4) / (n + z^2): unlike the normal
    approximation it stays inside [0, 1] and is not zero-width at k = 0 or k = n."""
    if n <= 0:
        return math.nan, math.nan
    if not 0 <= k <= n:
        raise ValueError(f"a share needs 0 <= k <= n, got k={k}, n={n}")
    z2 = z * z
    centre = (k + z2 / 2.0) / (n + z2)
    half = z * math.sqrt(k * (n - k) / n + z2 / 4.0) / (n + z2)
    # at k = 0 (k = n) the lower (upper) end is exactly 0 (1): centre and half-width cancel in exact arithmetic
    lo = 0.0 if k == 0 else max(0.0, centre - half)
    hi = 1.0 if k == n else min(1.0, centre + half)
    return lo, hi


def attempted(df: pd.DataFrame) -> pd.DataFrame:
    """The rows a method attempted (status not ``skipped``)."""
    return df[df["status"] != "skipped"]


def valid_of(df: pd.DataFrame) -> pd.Series:
    """The rows' verdict: the harness's ``valid`` column (False where missing), else recomputed from the
    metric columns (a run made before the verdict column existed)."""
    if "valid" in df.columns:
        return df["valid"].astype("boolean").fillna(False).astype(bool) & (df["status"] == "ok")
    return valid_mask(df)


def quantile(values: pd.Series, q: float) -> tuple[float, int]:
    """(the q-quantile of the finite numbers among ``values``, how many there were); NaN when none."""
    v = pd.to_numeric(values, errors="coerce").to_numpy(dtype=float)
    v = v[np.isfinite(v)]
    return (float(np.quantile(v, q)) if len(v) else math.nan), int(len(v))


def best_excess(df: pd.DataFrame) -> pd.Series:
    """Per row: length minus the shortest valid path of the same scenario in the run (m; NaN for a row that is
    not valid)."""
    v = valid_of(df)
    lengths = df["length"].where(v)
    best = lengths.groupby([df[c] for c in SCENARIO_KEY], dropna=False).transform("min")
    return (lengths - best).where(v)


def share_cell(k: int, n: int) -> str:
    """A share as "pct [lo, hi] (n)" in %, with its 95 % Wilson interval; "–" for n = 0."""
    if n == 0:
        return "–"
    lo, hi = wilson(k, n)
    return f"{100.0 * k / n:.3g} [{100.0 * lo:.3g}, {100.0 * hi:.3g}] ({n})"


#: a valid path shorter than the reference by more than this (m) disproves the reference's lower bound
REFERENCE_TOL = 1e-6


def shorter_than_reference(df: pd.DataFrame, tol: float = REFERENCE_TOL) -> tuple[int, pd.DataFrame]:
    """(how many valid rows have a finite ``length_ref``, the rows among them whose length is below
    ``length_ref - tol``)."""
    if "length_ref" not in df:
        return 0, df.iloc[:0]
    ref = pd.to_numeric(df["length_ref"], errors="coerce")
    checked = valid_of(df) & np.isfinite(ref.to_numpy(dtype=float))
    bad = checked & (pd.to_numeric(df["length"], errors="coerce") < ref - tol)
    return int(checked.sum()), df[bad]
