"""Speed scripts and studies, each runnable as ``python -m benchmark.speed.<name>``; results in ``results/``."""
