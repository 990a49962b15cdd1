"""Dubins paths: the steering primitive (``steer``: the six words in closed form, scalar and batched) apart
from the methods built on it: ``dubins`` (``method``: Dubins connections through the avoidance waypoints)
and ``dubins-fillet`` (``fillet``: the avoidance polyline with circular-arc corners), which share
``follow`` (the polyline, its poses, the clearance of a connection).

    from methods.dubins import shortest_path
    dp = shortest_path((0, 0, 0), (10, 5, 1.0), radius=2.0)      # DubinsPath: word, segments (m), path
"""

from .follow import (
    CLEARANCE_TOL,
    WaypointFollower,
    WaypointsInfeasible,
    WaypointsUnavailable,
    avoidance_polyline,
    connection_clearance,
    interior_headings,
    route_poses,
)
from .method import DubinsMethod
from .steer import (
    SNAP,
    TIE_RTOL,
    WORDS,
    DubinsBatch,
    DubinsError,
    DubinsPath,
    all_paths,
    shortest_path,
    shortest_paths,
    word_path,
)

__all__ = [
    "CLEARANCE_TOL", "SNAP", "TIE_RTOL", "WORDS", "DubinsBatch", "DubinsError", "DubinsMethod", "DubinsPath",
    "WaypointFollower", "WaypointsInfeasible", "WaypointsUnavailable", "all_paths", "avoidance_polyline",
    "connection_clearance", "interior_headings", "route_poses", "shortest_path", "shortest_paths", "word_path",
]

