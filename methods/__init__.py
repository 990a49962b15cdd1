"""uuvbench planners behind one interface.

    from methods import get_method, available
    result = get_method("g2cbs").plan(scenario)    # -> PlanResult(status, path, message, info)

Methods are registered by name with the module that defines them, imported on first use (so importing
``methods`` does not import CasADi or CVXPY).
"""

from __future__ import annotations

import importlib

from .base import STATUSES, Method, Param, ParameterError, PlanResult

__all__ = ["Method", "Param", "ParameterError", "PlanResult", "STATUSES", "available", "get_method",
           "get_method_class", "register"]

#: registry name -> "module:ClassName"
_REGISTRY: dict[str, str] = {
    "g2cbs-paper": "methods.g2cbs_paper:G2CBSPaper",
    "g2cbs": "methods.g2cbs_corrected:G2CBSCorrected",
    "dubins": "methods.dubins:DubinsMethod",
    "dubins-fillet": "methods.dubins_fillet:DubinsFillet",
    "casadi-bspline": "methods.casadi_bspline:CasadiBSpline",
    "convex-bspline": "methods.convex_bspline:ConvexBSpline",
    "ompl-rrtstar": "methods.peers.ompl:OMPLRRTstar",
    "ompl-bitstar": "methods.peers.ompl:OMPLBITstar",
    "clothoid-g2": "methods.peers.clothoid:ClothoidG2",
}
_LOADED: dict[str, type[Method]] = {}


def register(cls: type[Method]) -> type[Method]:
    """Class decorator registering a Method subclass under ``cls.name`` (for methods defined elsewhere,
    e.g. in tests)."""
    if not cls.name:
        raise ValueError("a registered Method needs a class-level name")
    _LOADED[cls.name] = cls
    _REGISTRY.setdefault(cls.name, f"{cls.__module__}:{cls.__qualname__}")
    return cls


def unregister(name: str) -> None:
    _LOADED.pop(name, None)
    _REGISTRY.pop(name, None)


def available() -> list[str]:
    """Names of the registered methods, sorted."""
    return sorted(_REGISTRY)


def get_method_class(name: str) -> type[Method]:
    if name in _LOADED:
        return _LOADED[name]
    if name not in _REGISTRY:
        raise KeyError(f"no method named {name!r}; available: {available()}")
    module, cls_name = _REGISTRY[name].split(":")
    cls = getattr(importlib.import_module(module), cls_name)
    _LOADED[name] = cls
    return cls


def get_method(name: str, **params) -> Method:
    """An instance of the method registered as ``name`` with ``params`` (validated)."""
    return get_method_class(name)(**params)
