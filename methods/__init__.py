"""uuvbench planners behind one interface.

    from methods import get_method, available
    result = get_method("g2cbs").plan(scenario)    # -> PlanResult(status, path, message, info)

Methods are registered by name in ``methods.registry`` with the module that defines them, and imported on
first use (so importing ``methods`` does not import CasADi or CVXPY).
"""

from __future__ import annotations

from .base import CONTINUITY_CLASSES, STATUSES, Capabilities, Method, Param, ParameterError, PlanResult
from .registry import available, get_method, get_method_class, register, unregister

__all__ = ["CONTINUITY_CLASSES", "Capabilities", "Method", "Param", "ParameterError", "PlanResult", "STATUSES",
           "available", "get_method", "get_method_class", "register", "unregister"]
