"""G2CBS: the seed paper's corner smoothing (eqs. 1-20) and its avoidance strategies (eqs. 21-33).

    from methods.g2cbs import smooth
    path = smooth(waypoints, kappa_max)        # lines along the legs, two cubic Bézier spirals per corner

Modules: ``equations`` (the paper's formulas, each once, with its equation number), ``corners`` (the
smoothing, readable reference), ``batch`` (``corner_spirals_batch``: many corners in one numpy pass),
``engine`` (the same on plain floats, for planners), ``paper`` (method ``g2cbs-paper``: steps a-p as
printed), ``corrected`` (method ``g2cbs``: the certified strategy; its parts in ``route``, ``groups``,
``certify``, ``detour``, ``frames``, ``chains``, ``bounds``). Importing this package imports the corner API
only, not the methods.
"""

from .batch import corner_spirals_batch
from .corners import (
    Corner,
    corner_distances,
    corner_pieces,
    corner_spirals,
    path_from_corners,
    smooth,
    smooth_corners,
    spiral_pieces,
)
from .equations import (
    C1,
    C2_EXACT,
    C2_PAPER,
    GAMMA_STRAIGHT,
    UTURN_MARGIN,
    C2Choice,
    constants,
    corner_cut,
    corner_d,
    deflection,
    gamma_max,
    peak_curvature,
)
from .errors import LegTooShortError, SmoothingError, UTurnError

__all__ = [
    "C1", "C2_EXACT", "C2_PAPER", "GAMMA_STRAIGHT", "UTURN_MARGIN", "C2Choice", "Corner", "LegTooShortError",
    "SmoothingError", "UTurnError", "constants", "corner_cut", "corner_d", "corner_distances", "corner_pieces",
    "corner_spirals", "corner_spirals_batch", "deflection", "gamma_max", "path_from_corners", "peak_curvature",
    "smooth", "smooth_corners", "spiral_pieces",
]
