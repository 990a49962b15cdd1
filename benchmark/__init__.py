"""uuvbench's benchmark: runs registered methods over scenario families and grades every returned path.

Subpackages, by concern (none imports one listed after it, except the CLI, which uses them all):

* ``benchmark.metrics``: the metric registry (one module per metric group) and validity;
* ``benchmark.sim``: the closed-loop tracking simulation (vehicle, guidance, engines);
* ``benchmark.harness``: config, jobs, dispatch, workers, timing limits, shards, the path store, manifest;
* ``benchmark.report``: tables, ``summary.md``, figures, the tracking section, the paper-case figures;
* ``benchmark.speed``: speed scripts and studies (``python -m benchmark.speed.<name>``);
* ``benchmark.cli``: the ``uuvbench`` command (``list``, ``run``, ``report``, ``case``).

A run directory holds ``runs.parquet`` (one row per job), ``paths.parquet`` (every ok path exactly) and
``manifest.json``; ``load_paths(run_dir)`` gives the paths back::

    import pandas as pd
    from benchmark import load_paths
    rows = pd.read_parquet("results/default/runs.parquet")
    paths = load_paths("results/default")          # job_id -> methods.geometry.Path
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover - typing only
    from methods.geometry import Path

__all__ = ["load_paths"]


def load_paths(run_dir: str | os.PathLike, role: str = "method") -> dict[str, Path]:
    """Every exact path a run stored, job id -> ``methods.geometry.Path``, bit for bit the one the method
    returned (``role="reference"``: the reference witness path of each job's scenario). See
    ``benchmark.harness.pathstore``."""
    from benchmark.harness.pathstore import load_paths as _load

    return _load(run_dir, role)
