"""Fault-injection methods (test plugins, importable so that worker processes find them: a run config names
this module in ``imports``): each one misbehaves the way a hostile or broken planner can, on every scenario.

* ``fault-exit``: ends its process with ``os._exit(3)`` (no exception, no cleanup);
* ``fault-signal``: kills its process with SIGSEGV (a crash in C);
* ``fault-systemexit``: raises ``SystemExit(3)``; ``fault-keyboard``: raises ``KeyboardInterrupt``;
  ``fault-generatorexit``: raises ``GeneratorExit``;
* ``fault-gil``: spins in native code that holds the GIL and never returns to the interpreter
  (``spin_holding_gil``: CPython's C loop of ``deque.extend`` over ``itertools.repeat``), so neither SIGALRM
  nor any thread of the process can stop it;
* ``fault-nan``: returns an ``ok`` path whose every sample, length aside, is NaN;
* ``fault-gap``: returns an ``ok`` path with a 5 m gap in the middle of its first leg.

Importing the module registers them; ``register_all()`` / ``unregister_all()`` are idempotent.
"""

from __future__ import annotations

import collections
import itertools
import math
import os
import signal

import numpy as np

import methods
from methods import Capabilities, Method, PlanResult
from methods.geometry import Line, Path, Piece

__all__ = ["NAMES", "spin_holding_gil", "register_all", "unregister_all"]


def spin_holding_gil(n: int | None = None) -> None:
    """Consume ``n`` items of ``itertools.repeat`` in C (forever when ``n`` is None) without returning to the
    interpreter: the GIL stays held and no Python signal handler runs until it ends."""
    items = itertools.repeat(None) if n is None else itertools.repeat(None, n)
    collections.deque(items, maxlen=0)


class _Fault(Method):
    capabilities = Capabilities(multiple_obstacles=True, continuity="G0")


class Exit(_Fault):
    """``os._exit(3)`` in plan."""

    name = "fault-exit"

    def _plan(self, scenario):
        os._exit(3)


class Segfault(_Fault):
    """SIGSEGV to its own process in plan."""

    name = "fault-signal"

    def _plan(self, scenario):
        os.kill(os.getpid(), signal.SIGSEGV)


class RaisesSystemExit(_Fault):
    name = "fault-systemexit"

    def _plan(self, scenario):
        raise SystemExit(3)


class RaisesKeyboardInterrupt(_Fault):
    name = "fault-keyboard"

    def _plan(self, scenario):
        raise KeyboardInterrupt("raised by the method, not by the user")


class RaisesGeneratorExit(_Fault):
    name = "fault-generatorexit"

    def _plan(self, scenario):
        raise GeneratorExit


class HoldsGil(_Fault):
    """Spins forever in native code holding the GIL."""

    name = "fault-gil"

    def _plan(self, scenario):
        spin_holding_gil()


class _NanPiece(Piece):
    """A piece of length 1 m whose positions, headings and curvatures are NaN."""

    @property
    def length(self) -> float:
        return 1.0

    def point_at(self, s):
        return np.full(np.shape(s) + (2,), math.nan)

    def heading_at(self, s):
        return np.full(np.shape(s), math.nan)

    def curvature_at(self, s):
        return np.full(np.shape(s), math.nan)

    def max_abs_curvature(self) -> float:
        return math.nan

    def max_abs_curvature_rate(self) -> float:
        return math.nan

    def project(self, p):
        return math.nan, math.nan


class NanPath(_Fault):
    name = "fault-nan"

    def _plan(self, scenario):
        return PlanResult("ok", Path([_NanPiece()]), "a path of NaN")


class GapPath(_Fault):
    name = "fault-gap"

    def _plan(self, scenario):
        w = np.asarray(scenario.waypoints, dtype=float)
        a, b = w[0], w[1]
        u = (b - a) / np.linalg.norm(b - a)
        mid = 0.5 * (a + b)
        pieces = [Line(a, mid), Line(mid + 5.0 * u, b + 5.0 * u)]
        pieces += [Line(w[i] + 5.0 * u, w[i + 1] + 5.0 * u) for i in range(1, len(w) - 1)]
        return PlanResult("ok", Path(pieces), "a 5 m gap on the first leg")


_CLASSES = (Exit, Segfault, RaisesSystemExit, RaisesKeyboardInterrupt, RaisesGeneratorExit, HoldsGil, NanPath,
            GapPath)
#: every fault method's registry name
NAMES = tuple(c.name for c in _CLASSES)


def register_all() -> None:
    for c in _CLASSES:
        methods.register(c)


def unregister_all() -> None:
    for n in NAMES:
        methods.unregister(n)


register_all()
