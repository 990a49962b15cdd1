"""Scenario model, the paper's case files and the registry of seeded scenario families."""

from .cases import case_names, load_case
from .families import Family, family_names, generate, get_family, make_scenario, register_family
from .model import Obstacle, Scenario, ScenarioError

__all__ = ["Family", "Obstacle", "Scenario", "ScenarioError", "case_names", "family_names", "generate",
           "get_family", "load_case", "make_scenario", "register_family"]
