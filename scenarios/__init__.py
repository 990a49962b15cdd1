"""Scenario model, the paper's case files and (in generators) seeded random scenario families."""

from .cases import case_names, load_case
from .model import Obstacle, Scenario, ScenarioError

__all__ = ["Obstacle", "Scenario", "ScenarioError", "case_names", "load_case"]
