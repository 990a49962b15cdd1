"""The method registry: one table of registered names, each with the module and class that defines it.

Methods are imported on first use, so importing ``methods`` does not import CasADi, CVXPY or OMPL. A method
whose module fails to import is reported by the harness as unavailable (its jobs become ``error`` rows);
the other methods are unaffected.
"""

from __future__ import annotations

import importlib

from .base import Method

__all__ = ["REGISTRY", "available", "get_method", "get_method_class", "register", "unregister"]

#: registry name -> "module:ClassName" (adding a method: one line here)
REGISTRY: dict[str, str] = {
    "g2cbs-paper": "methods.g2cbs.paper:G2CBSPaper",
    "g2cbs": "methods.g2cbs.corrected:G2CBSCorrected",
    "dubins": "methods.dubins.method:DubinsMethod",
    "dubins-fillet": "methods.dubins.fillet:DubinsFillet",
    "casadi-bspline": "methods.spline.casadi:CasadiBSpline",
    "convex-bspline": "methods.spline.convex:ConvexBSpline",
    "ompl-rrtstar": "methods.peers.ompl:OMPLRRTstar",
    "ompl-bitstar": "methods.peers.ompl:OMPLBITstar",
    "clothoid-g2": "methods.peers.clothoid:ClothoidG2",
}
_LOADED: dict[str, type[Method]] = {}


def register(cls: type[Method]) -> type[Method]:
    """Class decorator registering a Method subclass under ``cls.name`` (for methods defined elsewhere,
    e.g. in tests or plugins imported with ``uuvbench run --import MODULE``)."""
    if not cls.name:
        raise ValueError("a registered Method needs a class-level name")
    _LOADED[cls.name] = cls
    REGISTRY.setdefault(cls.name, f"{cls.__module__}:{cls.__qualname__}")
    return cls


def unregister(name: str) -> None:
    """Remove ``name`` from the registry (no error when it is not registered)."""
    _LOADED.pop(name, None)
    REGISTRY.pop(name, None)


def available() -> list[str]:
    """Names of the registered methods, sorted."""
    return sorted(REGISTRY)


def get_method_class(name: str) -> type[Method]:
    """The class registered as ``name``, imported on first use (KeyError listing the names when unknown)."""
    if name in _LOADED:
        return _LOADED[name]
    if name not in REGISTRY:
        raise KeyError(f"no method named {name!r}; available: {available()}")
    module, cls_name = REGISTRY[name].split(":")
    cls = getattr(importlib.import_module(module), cls_name)
    _LOADED[name] = cls
    return cls


def get_method(name: str, **params) -> Method:
    """An instance of the method registered as ``name`` with ``params`` (validated)."""
    return get_method_class(name)(**params)
