"""The physical reference: the shortest curvature-bounded path a valid path could be (issue 14).

    from benchmark.reference import reference, reference_columns
    ref = reference(scenario)          # Reference(length_ref, kind, length_taut, feasible, path, info)
    row.update(reference_columns(scenario, ref, status, length))

The method and its proofs: docs/reference.md. Modules: ``arcs`` (directed circles, tangents, chains),
``single`` (the one-circle candidate classes and the heading budget), ``taut`` (Euclidean bounds),
``witness`` (feasible paths and their exact verification), ``core`` (``reference``), ``study`` (the study
script, ``python -m benchmark.reference.study``).
"""

from .core import CLEARANCE_TOL, KAPPA_RTOL, REFERENCE_COLUMNS, Reference, ReferenceError, reference, reference_columns
from .witness import WITNESS_CLEARANCE

__all__ = ["CLEARANCE_TOL", "KAPPA_RTOL", "REFERENCE_COLUMNS", "Reference", "ReferenceError", "WITNESS_CLEARANCE",
           "reference", "reference_columns"]
