"""The spline optimisers around the obstacles: ``casadi-bspline`` (``casadi``: an NLP solved by IPOPT, verified
afterwards) and ``convex-bspline`` (``convex``: one convex program whose certificate holds on the whole
curve). Both use the avoidance window of ``window`` and what ``common`` holds for both.
"""
