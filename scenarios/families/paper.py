"""Family ``paper``: the seed paper's five cases, from the case files (``scenarios/cases/*.toml``)."""

from __future__ import annotations

from ..cases import case_names, load_case
from ..model import Scenario
from ._registry import Family


def _case(index: int) -> Scenario:
    sc = load_case(case_names()[index])
    return sc.with_(meta={**sc.meta, "index": index})


FAMILY = Family("paper", 0, "the seed paper's five cases (coordinates chosen to show each behaviour)",
                fixed=_case, count=lambda: len(case_names()))
