"""The closed-loop tracking simulation: a vehicle model (``vehicle``), LOS guidance and autopilot
(``guidance``), the tracking run and its metrics (``tracking``), with two engines (``vector_engine``, the
reference, and ``scalar_engine``, one track in plain floats) over shared inputs (``batch``). The simulation
never imports the report; the report's tracking section is ``benchmark.report.tracking``."""

from .guidance import GuidanceError, GuidanceParams, HeadingGains, SampledPaths, ilos_rate, los_course, rudder_command
from .tracking import METRIC_KEYS, TrackConfig, TrackResult, simulate, simulate_many, track_metrics, track_metrics_many
from .vehicle import N_STATES, VehicleError, VehicleParams, get_vehicle, rk4_step

__all__ = ["GuidanceError", "GuidanceParams", "HeadingGains", "SampledPaths", "ilos_rate", "los_course",
           "rudder_command", "METRIC_KEYS", "TrackConfig", "TrackResult", "simulate", "simulate_many", "track_metrics",
           "track_metrics_many", "N_STATES", "VehicleError", "VehicleParams", "get_vehicle", "rk4_step"]
