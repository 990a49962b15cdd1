"""The seed paper's five cases as TOML files in ``scenarios/cases/``.

The paper's figures, and with them its coordinates, are lost; each file says how its coordinates were
chosen to show the behaviour the paper describes.
"""

from __future__ import annotations

import tomllib
from importlib import resources

from .model import Obstacle, Scenario, ScenarioError

__all__ = ["case_names", "load_case", "case_description"]


def _case_files() -> dict[str, object]:
    root = resources.files("scenarios") / "cases"
    return {p.name[:-5]: p for p in root.iterdir() if p.name.endswith(".toml")}


def case_names() -> list[str]:
    """Names of the shipped cases (``paper-I`` ... ``paper-V``)."""
    return sorted(_case_files())


def _read(name: str) -> dict:
    files = _case_files()
    if name not in files:
        raise ScenarioError(f"no case named {name!r}; available: {sorted(files)}")
    return tomllib.loads(files[name].read_text(encoding="utf-8"))


def load_case(name: str) -> Scenario:
    """The ``Scenario`` of case ``name``."""
    d = _read(name)
    obs = [Obstacle(o["center"], o["radius"], o.get("margin", 0.0)) for o in d.get("obstacles", [])]
    meta = {"family": "paper", "claim": d.get("claim", ""), "expected_printed": d.get("expected_printed", "")}
    return Scenario(d["waypoints"], obs, d["kappa_max"], name=name, speed=d.get("speed", 1.67), meta=meta)


def case_description(name: str) -> dict:
    """The case file's text fields (description, the paper's claim)."""
    d = _read(name)
    return {k: v for k, v in d.items() if isinstance(v, str)}
