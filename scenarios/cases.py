"""The seed paper's five cases as TOML files in ``scenarios/cases/``.

The paper's figures, and with them its coordinates, are lost; each file says how its coordinates were
chosen to show the behaviour the paper describes. A case file holds ``waypoints`` ((N, 2), m),
``kappa_max`` (1/m), ``obstacles`` (a list of ``{center, radius, margin}``, m), optional ``name`` and
``speed`` (m/s), and the text fields ``description``, ``coordinates``, ``claim``, ``expected_printed``.
Every file is validated on its own: a bad file gives one ``ScenarioError`` naming the file and the field,
and never breaks the other cases.
"""

from __future__ import annotations

import os
import tomllib
from importlib import resources
from pathlib import Path as FsPath

from .model import Scenario, ScenarioError

__all__ = ["case_names", "load_case", "case_description", "TEXT_FIELDS"]

#: the text fields a case file may carry (strings)
TEXT_FIELDS = ("description", "coordinates", "claim", "expected_printed")


def _case_files() -> dict[str, object]:
    root = resources.files("scenarios") / "cases"
    return {p.name[:-5]: p for p in root.iterdir() if p.name.endswith(".toml")}


def case_names() -> list[str]:
    """Names of the shipped cases (``paper-I`` ... ``paper-V``)."""
    return sorted(_case_files())


def _is_path(name_or_path) -> bool:
    return isinstance(name_or_path, os.PathLike) or (isinstance(name_or_path, str) and (
        name_or_path.endswith(".toml") or os.sep in name_or_path))


def _read(name_or_path) -> tuple[str, dict]:
    """(label, parsed table) of a shipped case name or a case file path."""
    if _is_path(name_or_path):
        path = FsPath(name_or_path)
        label, stem = str(path), path.stem
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as e:
            raise ScenarioError(f"case file {label}: cannot be read ({e.strerror or e})") from None
    else:
        files = _case_files()
        if name_or_path not in files:
            raise ScenarioError(f"no case named {name_or_path!r}; available: {sorted(files)} (or give a path "
                                "to a .toml case file)")
        label, stem = f"case {name_or_path}", name_or_path
        text = files[name_or_path].read_text(encoding="utf-8")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{label}: not valid TOML: {e}") from None
    for k in TEXT_FIELDS:
        if k in data and not isinstance(data[k], str):
            raise ScenarioError(f"{label}: {k} must be a string, got {type(data[k]).__name__}")
    data.setdefault("name", stem)
    return label, data


def load_case(name_or_path: str | os.PathLike) -> Scenario:
    """The ``Scenario`` of a shipped case (by name) or of a case file (by path)."""
    label, d = _read(name_or_path)
    meta = {"family": "paper", "claim": d.get("claim", ""), "expected_printed": d.get("expected_printed", "")}
    fields = {k: v for k, v in d.items() if k not in TEXT_FIELDS}
    if "meta" in fields:
        raise ScenarioError(f"{label}: a case file has no meta field (its text fields are {list(TEXT_FIELDS)})")
    return Scenario.from_dict({**fields, "meta": meta}, source=label)


def case_description(name_or_path: str | os.PathLike) -> dict:
    """The case file's text fields (description, the paper's claim, ...)."""
    _, d = _read(name_or_path)
    return {k: v for k, v in d.items() if isinstance(v, str)}
