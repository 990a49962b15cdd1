"""The report of a run: tables, Markdown summary and figures (``uuvbench report RUN_DIR``)."""

from .tables import degenerate_table, load_runs, method_table, paired_table, strata_table, write_report

__all__ = ["write_report", "method_table", "paired_table", "degenerate_table", "strata_table", "load_runs"]
