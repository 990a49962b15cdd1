"""One colour per method, the same in every figure of a report, in ``uuvbench case``, and from run to run.

The shipped methods have fixed colours (the colour-blind-safe set of Okabe and Ito first, then others); any
other label (a plugin method, a variant such as ``g2cbs[d_policy=max-fit]``) takes a colour from
``SPARE`` picked by a stable hash of its label, so it never depends on which other methods a run holds.
Colours are ``#rrggbb`` strings (matplotlib, plotly and HTML all read them). The scene's other elements
have their own fixed colours: the route, the reference path, the obstacles and their safety circles.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Mapping
from types import MappingProxyType

__all__ = ["METHOD_COLOURS", "SPARE", "ROUTE", "REFERENCE", "OBSTACLE", "SAFETY", "colour", "colours"]

#: the shipped methods (and the peers) and their colours
METHOD_COLOURS: Mapping[str, str] = MappingProxyType({
    "g2cbs": "#0072B2",           # blue
    "g2cbs-paper": "#56B4E9",     # sky blue
    "dubins": "#E69F00",          # orange
    "dubins-fillet": "#D55E00",   # vermilion
    "casadi-bspline": "#009E73",  # bluish green
    "convex-bspline": "#CC79A7",  # reddish purple
    "ompl-rrtstar": "#8C6D31",    # ochre
    "ompl-bitstar": "#843C39",    # brick
    "clothoid-g2": "#7B4173",     # plum
})

#: colours for any other label (none equal to a fixed one, none black or grey)
SPARE: tuple[str, ...] = ("#1F77B4", "#FF7F0E", "#2CA02C", "#D62728", "#9467BD", "#BCBD22", "#17BECF",
                          "#E377C2", "#393B79", "#637939", "#AD494A", "#6B6ECF")

#: the scene: route polyline, reference path, physical obstacle (fill), safety circle (outline)
ROUTE = "#444444"
REFERENCE = "#000000"
OBSTACLE = "#A0A0A0"
SAFETY = "#505050"


def colour(label: str) -> str:
    """The colour of a method or variant ``label``: its fixed colour, else a pick from ``SPARE`` by a hash of
    the label (the same in every process and run)."""
    if not isinstance(label, str) or not label:
        raise ValueError(f"a method label must be a non-empty string, got {label!r}")
    if label in METHOD_COLOURS:
        return METHOD_COLOURS[label]
    digest = hashlib.blake2s(label.encode("utf-8"), digest_size=4).digest()
    return SPARE[int.from_bytes(digest, "big") % len(SPARE)]


def colours(labels: Iterable[str]) -> dict[str, str]:
    """``{label: colour(label)}`` for each distinct label, in first-seen order."""
    return {lab: colour(lab) for lab in dict.fromkeys(labels)}
