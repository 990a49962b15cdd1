"""One colour per method, the same in every figure and page of a report (and across reports).

The shipped methods have fixed colours (Okabe-Ito's colour-blind-safe set first, then Tableau's); any other
label (a plugin method, a variant such as ``g2cbs[d_policy=max-fit]``) gets a colour from ``EXTRA`` chosen
by a hash of the label, so it does not depend on which other methods a run has. Colours are ``#rrggbb``
strings, which matplotlib and plotly both accept.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Mapping
from types import MappingProxyType

__all__ = ["FIXED", "EXTRA", "ROUTE", "REFERENCE", "OBSTACLE", "SAFETY", "colour", "colours"]

#: the shipped methods (and the peers being added) and their colours
FIXED: Mapping[str, str] = MappingProxyType({
    "g2cbs": "#0072B2",            # blue
    "g2cbs-paper": "#56B4E9",      # sky blue
    "dubins": "#E69F00",           # orange
    "dubins-fillet": "#D55E00",    # vermilion
    "casadi-bspline": "#009E73",   # bluish green
    "convex-bspline": "#CC79A7",   # reddish purple
    "ompl": "#8C564B",             # brown
    "clothoid": "#9467BD",         # purple
})

#: colours for every other label (none of them equal to a FIXED one)
EXTRA: tuple[str, ...] = ("#1F77B4", "#FF7F0E", "#2CA02C", "#D62728", "#BCBD22", "#17BECF", "#7F7F7F",
                          "#AEC7E8", "#FFBB78", "#98DF8A", "#FF9896", "#C5B0D5", "#C49C94", "#F7B6D2")

#: what is not a method's path
ROUTE = "#555555"
REFERENCE = "#000000"
OBSTACLE = "#9E9E9E"
SAFETY = "#424242"


def colour(label: str) -> str:
    """The colour of the method (or variant) ``label``: fixed for shipped methods, else a stable hash pick."""
    if not isinstance(label, str) or not label:
        raise ValueError(f"a method label must be a non-empty string, got {label!r}")
    if label in FIXED:
        return FIXED[label]
    h = int.from_bytes(hashlib.sha1(label.encode("utf-8")).digest()[:4], "big")
    return EXTRA[h % len(EXTRA)]


def colours(labels: Iterable[str]) -> dict[str, str]:
    """``{label: colour(label)}`` for each distinct label, in first-seen order."""
    return {lab: colour(lab) for lab in dict.fromkeys(labels)}
