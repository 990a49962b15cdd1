"""``uuvbench``: list methods, run a benchmark, report on a run, draw a paper case.

    uuvbench list
    uuvbench run [--config FILE] [--methods M ...] [--family F ...] [-n N] [--seed S] [-j J] [--force-jobs]
                 [--backend process|dask|serial] [--scheduler ADDRESS] [--out DIR] [--resume] [--retry-failed]
                 [--track/--no-track] [--time-limit S] [--import MODULE ...]
                 [--force]
    uuvbench report RUN_DIR [--no-figures] [--no-html] [--replan]
    uuvbench show RUN_DIR SCENARIO [--replicate R] [--no-replan]
    uuvbench compare RUN_A RUN_B [--out DIR] [--valid-drop PTS] [--time-increase FRAC] [...]
    uuvbench case NAME --plot FILE [--method M ...]
    uuvbench encounter NAME [--method M] [--range D] [--plot FILE] [--half-angle DEG] [--latency S] [--sigma M]

Exit codes: 0 all fine; 2 some jobs ended in error, timeout or crashed (rows in the table); 3 ``compare``'s
gate failed; 1 a user error (one line on stderr: a bad config key, an unknown method or family, an unwritable
--out or one that holds a run, a missing run) or a failure of the harness itself (with its traceback); 130 the
run was interrupted (SIGINT/SIGTERM: the closing line counts the rows written and missing and gives the
--resume command).
"""

from __future__ import annotations

import argparse
import sys
import traceback

__all__ = ["main", "build_parser", "config_from_args"]


class _UserError(ValueError):
    """A command-line mistake the CLI reports in one line."""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="uuvbench", description="Benchmark of curvature-bounded UUV avoidance")
    sub = p.add_subparsers(dest="verb", required=True)
    sub.add_parser("list", help="registered methods and their parameters; scenario families")
    r = sub.add_parser("run", help="run methods over scenario families")
    r.add_argument("--config", help="TOML config (keys mirror these flags)")
    r.add_argument("--methods", nargs="+", help="registry names ('*' = all available)")
    r.add_argument("--family", nargs="+", help="only these families (random ones get -n or their config n)")
    r.add_argument("-n", type=int, help="scenarios per random family")
    r.add_argument("--seed", type=int, help="base seed")
    r.add_argument("-j", "--jobs", type=int, help="worker processes (at most the available cores)")
    r.add_argument("--force-jobs", action="store_true", default=None, help="allow -j above the available cores")
    r.add_argument("--backend", choices=["process", "dask", "serial", "loky"],
                   help="process (default; loky is its former name), dask, serial")
    r.add_argument("--scheduler", help="dask scheduler address (default: a local cluster)")
    r.add_argument("--out", default="results/run", help="run directory (default results/run)")
    r.add_argument("--resume", action="store_true", help="continue the run in --out: skip jobs that have a row")
    r.add_argument("--force", action="store_true", help="delete the run already in --out (and its report) first")
    r.add_argument("--retry-failed", action="store_true", help="with --resume: run error/timeout jobs again")
    r.add_argument("--track", action=argparse.BooleanOptionalAction, default=None,
                   help="tracking metrics on the tracking subset")
    r.add_argument("--time-limit", type=float, help="seconds per plan call")
    r.add_argument("--import", dest="imports", nargs="+", help="modules to import (test-only methods)")
    r.add_argument("--no-progress", action="store_true")
    rep = sub.add_parser("report", help="summary.md, summary.html, CSV tables, figures and scenario pages of a run")
    rep.add_argument("run_dir")
    rep.add_argument("--no-figures", action="store_true", help="no PNG figures")
    rep.add_argument("--no-html", action="store_true", help="no summary.html and no scenario pages")
    rep.add_argument("--replan", action="store_true",
                     help="plan again a sample row whose path the run did not store (a run made before the path "
                          "store); by default the report reads the run and never plans")
    rep.add_argument("--no-progress", action="store_true", help="do not print the stages")
    sh = sub.add_parser("show", help="write the page of one scenario of a run (RUN_DIR/scenarios/NAME.html)")
    sh.add_argument("run_dir")
    sh.add_argument("scenario", help="scenario name (as in the run's `scenario` column) or family:index")
    sh.add_argument("--replicate", type=int, help="replicate to show (default: the first)")
    sh.add_argument("--no-replan", action="store_true",
                    help="never plan again a row whose path the run did not keep (draw no path for it)")
    cmp_ = sub.add_parser("compare", help="run B against the baseline run A: verdicts per method and family, "
                                          "compare.md and compare.html; exit 3 when the gate fails")
    cmp_.add_argument("run_a", help="the baseline run directory")
    cmp_.add_argument("run_b", help="the candidate run directory")
    cmp_.add_argument("--out", help="where to write compare.md and compare.html (default: RUN_B)")
    cmp_.add_argument("--valid-drop", type=float, default=0.0,
                      help="gate: percentage points the valid %% may fall beyond its interval (default 0)")
    cmp_.add_argument("--time-increase", type=float, default=0.20,
                      help="gate: fraction the paired plan time may rise beyond its interval (default 0.20)")
    cmp_.add_argument("--length-tol", type=float, default=1e-3, help="m: a length change within it is 'same'")
    cmp_.add_argument("--clearance-tol", type=float, default=1e-3, help="m: a clearance change within it is 'same'")
    cmp_.add_argument("--time-tol", type=float, default=0.05, help="a plan-time ratio within 1 +- it is 'same'")
    cmp_.add_argument("--resamples", type=int, default=2000, help="bootstrap resamples (default 2000)")
    cmp_.add_argument("--seed", type=int, default=0, help="bootstrap seed (default 0)")
    c = sub.add_parser("case", help="draw a paper case with the methods' paths")
    c.add_argument("name")
    c.add_argument("--plot", required=True, help="output image file")
    c.add_argument("--method", nargs="+", dest="methods", help="methods to draw (default: casefig's default)")
    from .cli_encounter import add_parser as add_encounter  # issue 16: one sonar encounter

    add_encounter(sub)
    return p


def config_from_args(args: argparse.Namespace) -> dict:
    """The run config: the file (or defaults) with the flags applied on top, validated once, whole."""
    from scenarios.families import get_family

    from .harness.config import ConfigError, import_plugins, merge, normalise, read_config
    from .harness.schema import DEFAULT_CONFIG

    def _random(name: str) -> bool:
        return get_family(name).random  # an unknown name raises ScenarioError listing the families

    cfg = merge(DEFAULT_CONFIG, read_config(args.config) if args.config else {})
    if args.imports:  # first: the modules may register the families named below
        cfg["imports"] = [*(cfg["imports"] if isinstance(cfg["imports"], list) else []), *args.imports]
        import_plugins(cfg["imports"], cfg["python_path"])
    if args.methods:
        cfg["methods"] = list(args.methods)
        if isinstance(cfg["variants"], list):
            cfg["variants"] = [v for v in cfg["variants"] if not isinstance(v, dict) or v.get("method") in args.methods]
    if (args.family or args.n is not None) and not (
            isinstance(cfg["families"], dict) and all(isinstance(v, dict) for v in cfg["families"].values())):
        raise ConfigError(f"families = {cfg['families']!r}: must be a table of [families.NAME] tables")
    if args.family:
        fams = {}
        for f in args.family:
            fams[f] = dict(cfg["families"].get(f, {}))
            if _random(f) and "n" not in fams[f]:
                fams[f]["n"] = args.n if args.n is not None else get_family(f).default_n
        cfg["families"] = fams
    if args.n is not None:
        for f in cfg["families"]:
            if _random(f):
                cfg["families"][f]["n"] = args.n
    for k in ("seed", "jobs", "force_jobs", "backend", "scheduler", "track", "time_limit"):
        v = getattr(args, k)
        if v is not None:
            cfg[k] = v
    return normalise(cfg)


def _list(args=None) -> int:
    import methods
    from scenarios.families import family_names, get_family

    from .metrics import registry

    print("methods:")
    for name in methods.available():
        try:
            cls = methods.get_method_class(name)
        except Exception as e:  # noqa: BLE001
            print(f"  {name}  (unavailable: {type(e).__name__}: {e})")
            continue
        cap = cls.capabilities
        scope = "" if cap.multiple_obstacles else ", one obstacle only (skips scenarios with more)"
        print(f"  {name}  ({cls.__module__}.{cls.__name__}; promises {cap.continuity}{scope})")
        for pname, prm in cls.parameters.items():
            rng = f" choices={list(prm.choices)}" if prm.choices else ""
            if prm.low is not None or prm.high is not None:
                rng += f" range=[{prm.low}, {prm.high}]"
            print(f"      {pname} = {prm.default!r}{rng}  {prm.doc}")
    print("families:")
    for f in family_names():
        fam = get_family(f)
        kind = " [flown through the sonar encounter, one row per range]" if fam.kind == "encounter" else ""
        print(f"  {f}{kind}: {fam.doc}; " + (f"{fam.size} fixed scenarios" if not fam.random else "random; parameters "
                                               + ", ".join(f"{k}={v}" for k, v in fam.defaults.items())))
    print("metric groups (columns of every row; [decides validity: label]):")
    for g in registry.groups():
        verdict = f" [decides validity: {', '.join(r for r, _ in g.verdicts)}]" if g.decides_validity else ""
        print(f"  {g.name}: {g.doc}{verdict}; " + ", ".join(f"{c.name} ({c.unit})" for c in g.columns))
    return 0


def _closing_lines(s) -> list[tuple[str, bool]]:
    """The run's closing lines (text, to stderr?)."""
    counts = ", ".join(f"{k}: {v}" for k, v in sorted(s.counts.items()))
    if s.interrupted:
        lines = [(f"uuvbench: interrupted after {s.wall_time:.1f} s: {s.n_rows} of {s.n_jobs} rows written "
                  f"({counts or 'none'}), {s.n_missing} missing -> {s.out_dir}; runs.parquet not written", True)]
    else:
        lines = [(f"uuvbench: {s.n_run} of {s.n_jobs} jobs run in {s.wall_time:.1f} s -> {s.out_dir} ({counts})",
                  False)]
        if s.n_missing:
            lines.append((f"uuvbench: {s.n_missing} of {s.n_jobs} jobs have no row", True))
    if s.resume_command:
        lines.append((f"uuvbench: continue with: {s.resume_command}", True))
    if s.exit_code == 2:
        lines.append(("uuvbench: some jobs ended in error or timeout, or crashed (exit 2); see the message column",
                      True))
    return lines


def _run(args, argv: list[str]) -> int:
    from .harness.runner import run

    cfg = config_from_args(args)
    retry = ("error", "timeout", "crashed") if args.retry_failed else ()
    s = run(cfg, args.out, resume=args.resume, retry=retry, progress=not args.no_progress, argv=argv,
            force=args.force)
    for text, err in _closing_lines(s):
        print(text, file=sys.stderr if err else sys.stdout)
    return s.exit_code


def _report(args) -> int:
    from pathlib import Path as FsPath

    from .report import load_runs, reference_check, write_report
    from .report.stats import REFERENCE_TOL

    run_dir = FsPath(args.run_dir)
    if not (run_dir / "runs.parquet").is_file():
        why = "is not a directory" if not run_dir.is_dir() else "has no runs.parquet (an unfinished run? resume it)"
        raise _UserError(f"report: {str(run_dir)!r} {why}; give the --out directory of a finished uuvbench run")
    path = write_report(run_dir, figures=not args.no_figures, html=not args.no_html,
                        progress=not args.no_progress, replan=args.replan)
    html = path.with_name("summary.html")
    print(f"uuvbench: report written to {path}" + (f" and {html}" if not args.no_html and html.exists() else ""))
    df = load_runs(args.run_dir)
    if "length_ref" not in df:
        return 0
    n, bad = reference_check(df)
    print(f"uuvbench: reference check: {len(bad)} of {n} valid paths are shorter than the physical reference "
          f"(by more than {REFERENCE_TOL:g} m)")
    if len(bad):
        print("uuvbench: the reference must be a lower bound on every valid path: see the summary", file=sys.stderr)
        return 1
    return 0


def _show(args) -> int:
    from .report.pages import show

    path = show(args.run_dir, args.scenario, replicate=args.replicate, replan=not args.no_replan)
    print(f"uuvbench: {args.scenario} written to {path}")
    return 0


def _compare(args) -> int:
    from .report.compare import Thresholds, write_compare

    th = Thresholds(valid_drop=args.valid_drop, time_increase=args.time_increase, length_tol=args.length_tol,
                    clearance_tol=args.clearance_tol, time_tol=args.time_tol, resamples=args.resamples,
                    seed=args.seed)
    res, files = write_compare(args.run_a, args.run_b, args.out, th)
    t = res.table
    for verdict_col, what in (("valid_verdict", "valid %"), ("length_verdict", "length"),
                              ("time_verdict", "plan time")):
        counts = t[verdict_col].value_counts()
        print(f"uuvbench compare: {what}: " + ", ".join(f"{k} {counts.get(k, 0)}" for k in ("better", "same", "worse")))
    for f in res.failures:
        print(f"uuvbench compare: gate: {f}", file=sys.stderr)
    print(f"uuvbench compare: {res.n_pairs} paired jobs; gate {'FAILED' if res.failures else 'passed'}; "
          f"written {', '.join(map(str, files))}")
    return 3 if res.failures else 0


def _case(args) -> int:
    from .report.casefig import plot_case  # imported only for this verb

    if args.methods:
        plot_case(args.name, args.plot, methods=args.methods)
    else:  # casefig's own default set of methods
        plot_case(args.name, args.plot)
    print(f"uuvbench: {args.name} drawn to {args.plot}")
    return 0


def _encounter(args) -> int:
    from .cli_encounter import run_verb

    return run_verb(args)


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:  # argparse exits 2 on a usage error; 2 means "some jobs failed" here
        return 0 if e.code in (0, None) else 1
    from .harness.runner import EXIT_INTERRUPTED

    command = list(sys.argv) if argv is None else ["uuvbench", *argv]
    verbs = {"list": _list, "run": lambda a: _run(a, command), "report": _report, "show": _show,
             "compare": _compare, "case": _case, "encounter": _encounter}
    try:
        return verbs[args.verb](args)
    except KeyboardInterrupt:  # outside the dispatch (which closes the run itself): nothing was running
        print("uuvbench: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except ValueError as e:  # bad configuration, scenario input, run directory (ConfigError, ScenarioError...)
        kind = "" if isinstance(e, _UserError) else f"{type(e).__name__}: "
        print(f"uuvbench: {kind}{e}", file=sys.stderr)
        return 1
    except Exception as e:  # noqa: BLE001 - exit code 1: the harness itself failed
        traceback.print_exc()
        print(f"uuvbench: harness failure: {type(e).__name__}: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
