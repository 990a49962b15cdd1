"""Plugin modules of a run (config key ``imports``): imported before the config is checked, in every worker,
and by the report, so that the methods, metric groups and scenario families they register are known."""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Iterable

__all__ = ["import_modules"]


def import_modules(names: Iterable[str], paths: Iterable[str] = ()) -> None:
    """Put ``paths`` (made absolute) on sys.path, then import ``names`` (idempotent; ImportError as raised)."""
    for p in paths:
        p = os.path.abspath(p)
        if p not in sys.path:
            sys.path.insert(0, p)
    for m in names:
        importlib.import_module(m)
