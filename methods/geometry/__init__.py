"""The one home of uuvbench's geometry: every method and every metric uses these pieces.

Units: metres, radians (CCW from +x), curvature in 1/m (positive turning left).
"""

from .bspline import BSplineCurve, basis_matrix, bspline_to_path, clamped_knots, derivative_control_points
from .clothoid import Clothoid
from .path import Joint, Path
from .pieces import Arc, Bezier, CubicBezier, GeometryError, Line, Piece, wrap_angle

__all__ = [
    "Arc", "Bezier", "BSplineCurve", "Clothoid", "CubicBezier", "GeometryError", "Joint", "Line", "Path", "Piece",
    "basis_matrix", "bspline_to_path", "clamped_knots", "derivative_control_points", "wrap_angle",
]
