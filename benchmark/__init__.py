"""uuvbench's benchmark: runs registered methods over scenario families and grades every returned path.

Subpackages, by concern (none imports one listed after it, except the CLI, which uses them all):

* ``benchmark.metrics``: the metric registry (one module per metric group) and validity;
* ``benchmark.sim``: the closed-loop tracking simulation (vehicle, guidance, engines);
* ``benchmark.harness``: config, jobs, dispatch, workers, timing limits, shards, manifest;
* ``benchmark.report``: tables, ``summary.md``, figures, the tracking section, the paper-case figures;
* ``benchmark.speed``: speed scripts and studies (``python -m benchmark.speed.<name>``);
* ``benchmark.cli``: the ``uuvbench`` command (``list``, ``run``, ``report``, ``case``).
"""
