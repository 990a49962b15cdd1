"""Family ``encounter-paper``: the seed paper's five cases scaled to the modelled vehicle, for the encounter.

Each case file (``scenarios/cases``) is scaled geometrically so that its curvature bound is the ``encounter``
family's, kappa_max = 1/(1.25 R_min) (``benchmark.sim.encounter_cases.scaled_paper_cases``: every length times
f = kappa_case 1.25 R_min, 9.49 for Cases I-IV and 19 for Case V with the REMUS-100-class vehicle), and flown
at the vehicle's speed. A fixed family of kind ``encounter``: the harness runs each case through the sonar
encounter at every detection range of the run (``benchmark.harness.encounter_jobs``). Scenario names carry
the scale (``paper-I-x9.49``); ``meta["case"]`` is the case file's name, ``meta["scaled_by"]`` the factor.
"""

from __future__ import annotations

from ..cases import case_names
from ..model import Scenario
from ._registry import Family

__all__ = ["FAMILY"]


def _case(index: int) -> Scenario:
    from benchmark.sim.encounter_cases import scaled_paper_cases  # the vehicle model lives in the benchmark

    name = case_names()[index]
    sc = scaled_paper_cases()[index]
    return sc.with_(meta={**sc.meta, "family": "encounter-paper", "index": index, "case": name})


FAMILY = Family("encounter-paper", 18, "the paper's five cases scaled to the vehicle (kappa_max = 1/(1.25 R_min))",
                fixed=_case, count=lambda: len(case_names()), kind="encounter")
