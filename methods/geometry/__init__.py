"""The one home of uuvbench's geometry: every method and every metric uses these pieces.

One module per piece (``piece`` the interface, ``line``, ``arc``, ``bezier``, ``clothoid``), ``path`` (pieces
joined by arc length), ``bspline`` (clamped B-splines converted exactly to Bézier pieces), ``polyline`` (points
against a route) and ``unchecked`` (builders for planners that hold valid floats).

Units: metres, radians (CCW from +x), curvature in 1/m (positive turning left).
"""

from .arc import Arc
from .bezier import Bezier, CubicBezier
from .bspline import BSplineCurve, basis_matrix, bspline_to_path, clamped_knots, derivative_control_points
from .clothoid import Clothoid
from .line import Line
from .path import Joint, Path
from .piece import GeometryError, Piece, frozen, wrap_angle

__all__ = [
    "Arc", "Bezier", "BSplineCurve", "Clothoid", "CubicBezier", "GeometryError", "Joint", "Line", "Path", "Piece",
    "basis_matrix", "bspline_to_path", "clamped_knots", "derivative_control_points", "frozen", "wrap_angle",
]
