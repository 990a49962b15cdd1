"""What every metric group computes from: the path, the scenario, the settings, and the quantities several
groups share (joints, samples, length), each computed once, on first use."""

from __future__ import annotations

import math
from collections.abc import Mapping
from functools import cached_property
from typing import Any

import numpy as np

from methods.geometry import Bezier, Path
from scenarios import Scenario

__all__ = ["MetricContext", "sample_points"]


def sample_points(path: Path, step: float) -> np.ndarray:
    """Points along the path (m, scenario frame), consecutive ones at most about ``step`` m apart, every
    piece's ends included.

    Béziers are sampled evenly in their parameter (no arc-length inversion) with enough points that the
    largest chord stays under ``step`` (speed bound from the derivative's control polygon)."""
    chunks = []
    for p in path.pieces:
        if isinstance(p, Bezier):
            vmax = p.degree * float(np.max(np.hypot(*np.diff(p.P, axis=0).T)))
            m = max(int(math.ceil(vmax / step)), 1) + 1
            chunks.append(p.point_t(np.linspace(0.0, 1.0, m)))
        else:
            m = max(int(math.ceil(p.length / step)), 1) + 1
            chunks.append(p.point_at(np.linspace(0.0, p.length, m)))
    return np.concatenate(chunks)


class MetricContext:
    """A path planned for a scenario, with the metric settings (``setting_defaults()`` merged with the
    run's ``[metrics]`` section). Shared quantities are cached properties: ``joints`` (``path.joints()``),
    ``samples`` (``sample_points(path, settings["step"])``), ``length`` (m)."""

    def __init__(self, path: Path, scenario: Scenario, settings: Mapping[str, Any]):
        self.path = path
        self.scenario = scenario
        self.settings = settings

    @cached_property
    def joints(self) -> list:
        return self.path.joints()

    @cached_property
    def samples(self) -> np.ndarray:
        return sample_points(self.path, self.settings["step"])

    @cached_property
    def length(self) -> float:
        return self.path.length
