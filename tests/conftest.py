"""Hypothesis profiles.

``ci`` (what ``make test`` and ``.ci/run`` use): derandomised, so a run draws the same examples on every
machine and a CI failure reproduces locally. ``explore`` (``make test-explore``): fresh random examples each
run (the tests' own example counts), to look for new counter-examples; a failure found there is pinned with
``@example`` in its test before it is fixed.
"""

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("explore", print_blob=True)
