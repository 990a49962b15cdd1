"""The metric registry: every column the harness computes from a returned path, grouped by concern.

A *metric group* declares its columns (name, unit, dtype, one-line meaning), the settings it reads (config
section ``[metrics]``, with defaults), whether it decides a path's validity (its ``invalid_reason`` label and
the ``Check`` a valid row passes) and a ``compute(ctx)`` over a shared ``MetricContext`` (path, scenario,
settings; joints and samples computed once, on first use). The harness calls every registered group on
every ok path (``benchmark.metrics.path_metrics``) and gives the row its verdict from the groups' checks
(``benchmark.metrics.validity``); the report reads column names, units and validity from here only.

A group may decide validity on several grounds, each with its own label (``MetricGroup.checks``: e.g. the
continuity group rejects a path for a ``gap`` and, separately, for a ``corner``).

Adding a metric group to the package: one module under ``benchmark/metrics/`` defining ``GROUP =
MetricGroup(...)``, and its name in ``MODULES`` below. From outside the package (a plugin): a module that calls
``register(GROUP)`` when imported, named in the run config's ``imports`` (the workers import it too).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover - typing only
    import pandas as pd

    from .context import MetricContext

__all__ = ["MetricError", "Column", "Check", "MetricGroup", "MODULES", "CORE_SETTINGS", "register", "unregister",
           "groups", "group", "columns", "column", "setting_defaults", "DTYPES"]

#: the groups shipped with the package, in column order (modules of ``benchmark.metrics``)
MODULES: tuple[str, ...] = ("size", "curvature", "continuity", "clearance", "route_fidelity", "ends", "route",
                           "folds")

#: settings every group may read through the context: ``step`` (m), the largest arc-length spacing of
#: ``MetricContext.samples``
CORE_SETTINGS: Mapping[str, Any] = MappingProxyType({"step": 0.25})

#: the value kinds a column may declare (``bool`` columns are None when a row has no path)
DTYPES = ("float", "int", "bool", "str")


class MetricError(ValueError):
    """A metric group or a metric setting is malformed (unknown setting, duplicate column, bad declaration)."""


@dataclass(frozen=True)
class Column:
    """One column of ``runs.parquet``: ``unit`` ("m", "1/m", "rad", "-", ...), ``dtype`` (one of ``DTYPES``),
    ``doc`` (one line), and for a bool column optionally ``flag``: the short label the report prints beside an
    ok row on which it is True (e.g. "folds")."""

    name: str
    unit: str
    dtype: str
    doc: str
    flag: str = ""

    def __post_init__(self) -> None:
        if not (isinstance(self.name, str) and self.name.isidentifier()):
            raise MetricError(f"a column name must be an identifier, got {self.name!r}")
        if self.dtype not in DTYPES:
            raise MetricError(f"column {self.name!r}: dtype must be one of {DTYPES}, got {self.dtype!r}")
        if not (isinstance(self.doc, str) and self.doc.strip()):
            raise MetricError(f"column {self.name!r} needs a one-line doc")
        if self.flag and self.dtype != "bool":
            raise MetricError(f"column {self.name!r}: only a bool column has a flag")

    @property
    def empty(self) -> Any:
        """The value of a row without a path: None (bool), "" (str), NaN (numbers)."""
        return None if self.dtype == "bool" else "" if self.dtype == "str" else math.nan


def _number(v: Any) -> float:
    """A row value as a float (NaN for None, text or anything else that is not a real number)."""
    if v is None or isinstance(v, str):
        return math.nan
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _is(v: Any, target: float) -> bool:
    """A flag's value equals ``target`` (0.0 = False, 1.0 = True); None and NaN equal nothing."""
    return _number(v) == target


@dataclass(frozen=True)
class Check:
    """What an ok row must satisfy to pass a validity-deciding group: every column of ``false`` is False,
    every column of ``true`` is True, every column of ``at_most`` is <= its limit (in the column's unit). A
    missing value (None, NaN) fails. A column absent from the table (a run made before it existed) is not
    checked."""

    false: tuple[str, ...] = ()
    true: tuple[str, ...] = ()
    at_most: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "at_most", MappingProxyType(dict(self.at_most)))
        if not (self.false or self.true or self.at_most):
            raise MetricError("a Check needs at least one condition")
        for col, lim in self.at_most.items():
            if isinstance(lim, bool) or not isinstance(lim, (int, float)) or not math.isfinite(lim):
                raise MetricError(f"Check limit of {col!r} must be a finite number, got {lim!r}")

    @property
    def names(self) -> tuple[str, ...]:
        return (*self.false, *self.true, *self.at_most)

    def row_passes(self, row: Mapping[str, Any]) -> bool:
        """Whether one row (column name -> value) passes: the same rule as ``passes`` on a one-row table
        (a missing value fails; an absent column is not checked)."""
        for col in self.false:
            if col in row and not _is(row[col], 0.0):
                return False
        for col in self.true:
            if col in row and not _is(row[col], 1.0):
                return False
        for col, lim in self.at_most.items():
            if col in row:
                v = _number(row[col])
                if not v <= lim:  # NaN fails
                    return False
        return True

    def passes(self, df: pd.DataFrame) -> pd.Series:
        """Boolean Series over the rows of ``df``: True where every condition holds."""
        import pandas as pd

        ok = pd.Series(True, index=df.index)
        for col in self.false:
            if col in df:
                ok &= df[col].astype("float").eq(0.0)
        for col in self.true:
            if col in df:
                ok &= df[col].astype("float").eq(1.0)
        for col, lim in self.at_most.items():
            if col in df:
                ok &= pd.to_numeric(df[col], errors="coerce").le(lim)
        return ok

    def describe(self, units: Mapping[str, str]) -> str:
        """The conditions in words, e.g. "`folds` false and `start_pos_error`, `end_pos_error` <= 0.001 m"."""
        def names(cols) -> str:
            return ", ".join(f"`{c}`" for c in cols)

        parts = [f"{names(cols)} {word}" for cols, word in ((self.false, "false"), (self.true, "true")) if cols]
        bounds: dict[str, list[str]] = {}
        for c, lim in self.at_most.items():
            unit = units.get(c, "-")
            bounds.setdefault(f"<= {lim:g}" + (f" {unit}" if unit != "-" else ""), []).append(c)
        parts += [f"{names(cols)} {bound}" for bound, cols in bounds.items()]
        return " and ".join(parts)


@dataclass(frozen=True)
class MetricGroup:
    """A group of metric columns computed together.

    name: unique label; doc: one line; columns: what ``compute`` returns, in column order; compute: called
    with a ``MetricContext``, returns a mapping with exactly the columns' names; settings: the settings this
    group reads (name -> default), beside ``CORE_SETTINGS``; invalid_reason: the label this group gives an ok
    path it rejects ("" = the group reports, never decides); check: what a valid row satisfies (required
    exactly when ``invalid_reason`` is set; its columns must be the group's own); checks: further grounds of
    rejection, label -> Check (a group that rejects for several distinct reasons). ``verdicts`` lists them
    all, ``(invalid_reason, check)`` first.
    """

    name: str
    doc: str
    columns: tuple[Column, ...]
    compute: Callable[[MetricContext], Mapping[str, Any]]
    settings: Mapping[str, Any] = field(default_factory=dict)
    invalid_reason: str = ""
    check: Check | None = None
    checks: Mapping[str, Check] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "columns", tuple(self.columns))
        object.__setattr__(self, "settings", MappingProxyType(dict(self.settings)))
        object.__setattr__(self, "checks", MappingProxyType(dict(self.checks)))
        if not (isinstance(self.name, str) and self.name):
            raise MetricError(f"a metric group needs a name, got {self.name!r}")
        if not self.columns or not all(isinstance(c, Column) for c in self.columns):
            raise MetricError(f"metric group {self.name!r}: columns must be a non-empty sequence of Column")
        names = [c.name for c in self.columns]
        if len(set(names)) != len(names):
            raise MetricError(f"metric group {self.name!r} declares a column twice: {names}")
        if not callable(self.compute):
            raise MetricError(f"metric group {self.name!r}: compute must be callable")
        if bool(self.invalid_reason) != (self.check is not None):
            raise MetricError(f"metric group {self.name!r}: a group decides validity with both an invalid_reason "
                              "and a check, or with neither")
        for reason, check in self.checks.items():
            if not (isinstance(reason, str) and reason.isidentifier()) or not isinstance(check, Check):
                raise MetricError(f"metric group {self.name!r}: checks map a label (an identifier) to a Check, "
                                  f"got {reason!r}: {check!r}")
        if self.invalid_reason in self.checks:
            raise MetricError(f"metric group {self.name!r}: label {self.invalid_reason!r} is given twice")
        for reason, check in self.verdicts:
            foreign = set(check.names) - set(names)
            if foreign:
                raise MetricError(f"metric group {self.name!r}: its check {reason!r} reads {sorted(foreign)}, "
                                  f"which are not its columns {names}")

    @property
    def verdicts(self) -> tuple[tuple[str, Check], ...]:
        """Every (invalid_reason label, Check) of the group, in order; empty when it never decides."""
        first = ((self.invalid_reason, self.check),) if self.check is not None else ()
        return first + tuple(self.checks.items())

    @property
    def decides_validity(self) -> bool:
        return bool(self.verdicts)


_GROUPS: list[MetricGroup] = []
_LOADED = False


def _load() -> None:
    global _LOADED
    if _LOADED:
        return
    _LOADED = True  # before the imports: a shipped module that registers nothing must not loop
    for m in MODULES:
        mod = importlib.import_module(f"{__package__}.{m}")
        _add(mod.GROUP)


def _add(g: MetricGroup) -> None:
    if not isinstance(g, MetricGroup):
        raise MetricError(f"register() takes a MetricGroup, got {type(g).__name__}")
    if any(x.name == g.name for x in _GROUPS):
        raise MetricError(f"a metric group named {g.name!r} is already registered")
    taken = {c.name: x.name for x in _GROUPS for c in x.columns}
    clash = [c.name for c in g.columns if c.name in taken]
    if clash:
        raise MetricError(f"metric group {g.name!r}: column(s) {clash} already belong to "
                          f"{sorted({taken[c] for c in clash})}")
    labels = {r: x.name for x in _GROUPS for r, _ in x.verdicts}
    dup = [r for r, _ in g.verdicts if r in labels]
    if dup:
        raise MetricError(f"metric group {g.name!r}: invalid_reason label(s) {dup} already belong to "
                          f"{sorted({labels[r] for r in dup})}")
    known = dict(CORE_SETTINGS)
    for x in _GROUPS:
        known.update(x.settings)
    for k, v in g.settings.items():
        if k in known and known[k] != v:
            raise MetricError(f"metric group {g.name!r}: setting {k!r} defaults to {v!r}, but {known[k]!r} "
                              "elsewhere")
    _GROUPS.append(g)


def register(group: MetricGroup) -> MetricGroup:
    """Add ``group`` after the registered ones (its columns come last in every row); returns it."""
    _load()
    _add(group)
    return group


def unregister(name: str) -> None:
    """Remove the group ``name`` (MetricError when unknown)."""
    _load()
    for i, g in enumerate(_GROUPS):
        if g.name == name:
            del _GROUPS[i]
            return
    raise MetricError(f"no metric group named {name!r}; registered: {[g.name for g in _GROUPS]}")


def groups() -> tuple[MetricGroup, ...]:
    """Every registered group, in column order."""
    _load()
    return tuple(_GROUPS)


def group(name: str) -> MetricGroup:
    for g in groups():
        if g.name == name:
            return g
    raise MetricError(f"no metric group named {name!r}; registered: {[g.name for g in groups()]}")


def columns() -> Iterator[Column]:
    """Every registered column, in order."""
    for g in groups():
        yield from g.columns


def column(name: str) -> Column:
    """The registered column ``name`` (MetricError naming the registered ones when unknown)."""
    for c in columns():
        if c.name == name:
            return c
    raise MetricError(f"no metric column named {name!r}; registered: {[c.name for c in columns()]}")


def setting_defaults() -> dict[str, Any]:
    """Every metric setting with its default: ``CORE_SETTINGS``, then each group's in order."""
    out = dict(CORE_SETTINGS)
    for g in groups():
        out.update(g.settings)
    return out
