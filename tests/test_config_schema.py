"""The run config's schema: every key refuses a bad value of each kind in one line naming it, before any job
(issue 17); the cross-key rules and the registries' checks; the generated reference; the CLI's one-line
errors for user mistakes."""

from __future__ import annotations

import math
import time
from pathlib import Path as FsPath

import helpers_methods as hm
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmark.harness import schema
from benchmark.harness.config import ConfigError, merge, normalise
from benchmark.harness.schema import FAMILY_KEYS, METRIC_KEYS, SCHEMA, available_cores

TESTS = str(FsPath(__file__).resolve().parent)
ROOT = FsPath(TESTS).parent
#: a small valid config every test changes one key of
BASE = {"methods": ["g2cbs"], "families": {"single": {"n": 2}}, "backend": "serial", "jobs": 1}


@pytest.fixture(autouse=True)
def _registered():
    hm.register_all()
    yield
    hm.unregister_all()


def _with(name: str, value) -> dict:
    """BASE with ``name`` (dotted) set to ``value``."""
    cfg = merge(BASE, {})
    *sections, last = name.split(".")
    d = cfg
    for s in sections:
        d = d.setdefault(s, {})
    d[last] = value
    return cfg


def _refused(cfg: dict, *needles: str) -> str:
    with pytest.raises(ConfigError) as e:
        normalise(cfg)
    msg = str(e.value)
    assert "\n" not in msg, msg
    for n in needles:
        assert n in msg, (n, msg)
    return msg


def _bad_values(k: schema.Key) -> list:
    """A bad value of each kind for key ``k``: wrong types, non-finite numbers, out of range, bad choices."""
    wrong_type = {"int": [1.5, "3", True, [1], math.nan], "number": ["1.0", True, [1.0], {"a": 1}],
                  "bool": [1, 0, "true", [True]], "str": [5, ["a"], True, 1.5],
                  "strings": [[1], [None], [["a"]], 5], "families": [[1], "paper", 5], "tables": [{"a": 1}, [1], 5],
                  "table": [5, [1], "x", True]}[k.kind]
    out = list(wrong_type)
    if k.kind == "number":
        out += [math.nan, math.inf, -math.inf]
    if k.kind in ("int", "number"):
        if k.low is not None:
            out.append(k.low if k.low_open else k.low - 1)
        if k.high is not None:
            out += [k.high + 1, k.high * 10 + 10]
    if not k.none_ok and k.kind not in ("table", "tables"):
        out.append(None)
    if k.choices:
        out.append("no-such-choice")
    if k.name == "methods":  # a single name is taken as a list
        out = [v for v in out if not isinstance(v, str)]
    return out


@pytest.mark.parametrize("k", [*SCHEMA, *METRIC_KEYS], ids=lambda k: k.name)
def test_every_key_refuses_a_bad_value_of_each_kind_naming_the_key_the_value_and_what_is_allowed(k):
    name = k.name
    for v in _bad_values(k):
        msg = _refused(_with(name, v), name)
        if name not in ("families", "metrics", "methods", "variants"):
            assert schema._short_repr(v) in msg and ("must" in msg or "at most" in msg), msg


@pytest.mark.parametrize("k", [k for k in (*SCHEMA, *METRIC_KEYS) if k.kind in ("int", "number")],
                         ids=lambda k: k.name)
def test_every_number_key_accepts_its_closed_bounds_and_its_default(k):
    cfg = normalise(_with(k.name, k.default)) if k.default is not None else None
    if cfg is not None:
        assert _get(cfg, k.name) == k.default
    for bound in (k.low, k.high):
        if bound is None or (bound == k.low and k.low_open) or k.name == "jobs":
            continue
        if k.name == "timing.min_repeats":
            cfg = normalise(merge(_with("timing.repeats", 1000), {"timing": {"min_repeats": bound}}))
        elif k.name == "replicates":
            cfg = normalise(_with(k.name, bound))
        else:
            cfg = normalise(_with(k.name, bound))
        v = _get(cfg, k.name)
        assert v == bound and type(v) is (int if k.kind == "int" else float)


def _get(cfg, name):
    for part in name.split("."):
        cfg = cfg[part]
    return cfg


@pytest.mark.parametrize("family", ["single", "paper"])
def test_the_keys_of_a_family_table_refuse_a_bad_value_of_each_kind(family):
    size = 5 if family == "paper" else 1_000_000
    for n in (1.5, "3", True, math.nan, -1, size + 1, [2]):
        _refused(_with("families", {family: {"n": n}}), f"families.{family}.n (-n) = ", "must be an integer in [0, ")
    for params in (5, [1], "x", True):
        _refused(_with("families", {family: {"n": 1, "params": params}}), f"families.{family}.params = ",
                 "must be a table")


def test_the_reported_corrupting_configs_are_refused_at_once():
    """The six of issue 17 (each used to corrupt results, write nothing or hang), each refused in < 1 s."""
    cases = [({"metrics": {"kappa_rtol": math.nan}}, "metrics.kappa_rtol = nan: must be a finite number"),
             ({"metrics": {"step": -1}}, "metrics.step = -1: must be a finite number in (0, 10] m"),
             ({"metrics": {"step": 0}}, "metrics.step = 0:"),
             ({"chunk": -1}, "chunk = -1: must be an integer in [0, 10,000]"),
             ({"jobs": 1_000_000}, "jobs (-j/--jobs) = 1000000: at most "),
             ({"replicates": 1e9}, "replicates = 1000000000.0: must be an integer in [1, 1,000] (not a float)"),
             ({"replicates": 1000, "families": {"single": {"n": 1_000_000}}},
              "the config makes 1,000,000,000 jobs (1 methods x 1,000,000 scenarios x 1000 replicates)")]
    for over, text in cases:
        t0 = time.perf_counter()
        _refused(merge(BASE, over), text)
        assert time.perf_counter() - t0 < 1.0


def test_unknown_keys_and_sections_that_are_not_tables():
    _refused(merge(BASE, {"replicate": 2}), "unknown config key(s) ['replicate']", "allowed:")
    _refused(merge(BASE, {"timing": {"repeat": 2}}), "unknown key(s) ['repeat'] in [timing]", "repeats")
    _refused(merge(BASE, {"paths": {"max_point": 2}}), "in [paths]")
    _refused({**BASE, "timing": 5}, "timing = 5: must be a table ([timing])")
    _refused(merge(BASE, {"metrics": {"stepp": 0.5}}), "unknown metric setting(s) ['stepp'] in [metrics]", "step")
    _refused(merge(BASE, {"families": {"single": {"n": 2, "size": 3}}}), "unknown key(s) ['size'] in [families.single]")


def test_jobs_are_bounded_by_the_available_cores_unless_forced():
    cores = available_cores()
    assert normalise(_with("jobs", cores))["jobs"] == cores
    _refused(_with("jobs", cores + 1), f"jobs (-j/--jobs) = {cores + 1}: at most {cores} (the cores available",
             "force_jobs = true (--force-jobs)")
    forced = normalise(merge(BASE, {"jobs": cores + 1, "force_jobs": True}))
    assert forced["jobs"] == cores + 1
    _refused(merge(BASE, {"jobs": 257, "force_jobs": True}), "jobs (-j/--jobs) = 257: at most 256, even with "
             "force_jobs")
    assert schema.DEFAULT_CONFIG["jobs"] == min(2, cores)


def test_keys_that_constrain_each_other():
    _refused(merge(BASE, {"timing": {"repeats": 3, "min_repeats": 4}}), "timing.min_repeats = 4: must be <= "
             "timing.repeats (3)")
    _refused(_with("scheduler", "tcp://127.0.0.1:8786"), "scheduler (--scheduler) = 'tcp://127.0.0.1:8786': is read "
             "by backend = 'dask' only, but backend is 'serial'")
    assert normalise(merge(BASE, {"backend": "dask", "scheduler": "tcp://h:1"}))["scheduler"] == "tcp://h:1"
    assert normalise(_with("backend", "loky"))["backend"] == "process"  # the former name


def test_methods_variants_families_and_plugins_are_checked_against_their_registries(tmp_path):
    import methods
    msg = _refused(_with("methods", ["g2cbs", "no-such-method"]), "['no-such-method']: unknown method name(s)")
    assert all(m in msg for m in methods.available())
    _refused(_with("methods", []), "must name at least one method")
    _refused(_with("variants", [{"method": "nope"}]), "variants[0].method = 'nope': unknown method name")
    _refused(_with("variants", [{"method": "g2cbs", "params": {"no_such": 1}}]), "variants[0].params",
             "has no parameter(s) ['no_such']")
    _refused(_with("variants", [{"method": hm.POLYLINE, "params": {"scale": 11.0}}]), "variants[0].params",
             "must be <= 10.0")
    _refused(_with("variants", [{"params": {}}]), "variants[0] = {'params': {}}: a variant is")
    _refused(_with("families", {"nope": {}}), "families.nope: unknown scenario family 'nope'", "single")
    _refused(_with("families", {}), "families = {}: must be a table of at least one")
    _refused(_with("families", {"single": 3}), "families.single = 3: must be a table")
    _refused(_with("families", {"single": {"n": -1}}), "families.single.n (-n) = -1: must be an integer in [0, ")
    _refused(_with("families", {"paper": {"n": 6}}), "families.paper.n (-n) = 6: must be an integer in [0, 5]")
    _refused(_with("families", {"single": {"n": 2, "params": {"radiuss": 3.0}}}), "families.single.params:",
             "has no parameter(s) ['radiuss']")
    _refused(_with("families", {"single": {"n": 2, "params": {"radius": "big"}}}),
             "families.single.params = {'radius': 'big'}: the family cannot draw its first scenario with them")
    _refused(_with("families", {"paper": {"params": {"x": 1}}}), "families.paper.params:", "takes no parameters")
    assert normalise(_with("families", {"single": {}}))["families"] == {"single": {"n": 20}}  # its default_n
    assert normalise(_with("families", {"paper": {"n": 2}}))["families"] == {"paper": {"n": 2}}
    _refused(_with("tracking.all_of", ["paper", "nope"]), "tracking.all_of = ['nope']: unknown scenario family")
    _refused(_with("python_path", [str(tmp_path / "missing")]), "python_path[0] = ", "must be an existing directory")
    _refused(_with("imports", ["not a module"]), "imports[0] (--import) = 'not a module': must be a module name")
    _refused(_with("imports", ["no_such_module_for_uuvbench"]), "imports (--import): ModuleNotFoundError")


def test_a_plugin_metric_setting_takes_the_type_of_its_default():
    import plugins_bench

    plugins_bench.register_all()
    try:
        ok = normalise(merge(BASE, {"imports": ["plugins_bench"], "metrics": {"toy_max_joints": 3}}))
        assert ok["metrics"]["toy_max_joints"] == 3 and ok["metrics"]["step"] == 0.25
        for bad in (1.5, "3", True, math.nan):
            _refused(merge(BASE, {"imports": ["plugins_bench"], "metrics": {"toy_max_joints": bad}}),
                     "metrics.toy_max_joints = ")
    finally:
        plugins_bench.unregister_all()


_ANY = st.one_of(st.none(), st.booleans(), st.integers(-10**20, 10**20), st.floats(allow_nan=True),
                 st.text(max_size=8), st.lists(st.one_of(st.integers(), st.text(max_size=5)), max_size=3),
                 st.dictionaries(st.text(max_size=5), st.integers(), max_size=2))
#: keys whose values are not drawn at random: importing or path-adding arbitrary strings has side effects
_DRAWN = [k for k in (*SCHEMA, *METRIC_KEYS) if k.name not in ("imports", "python_path")]


@settings(max_examples=300, deadline=None)
@given(k=st.sampled_from(_DRAWN), value=_ANY)
def test_any_value_of_any_key_is_taken_as_checked_or_refused_in_one_line(k, value):
    cfg = _with(k.name, value)
    try:
        out = normalise(cfg)
    except ConfigError as e:
        assert "\n" not in str(e) and k.name.split(".")[0] in str(e)
        return
    got = _get(out, k.name)
    if k.kind in ("int", "number"):
        assert got is None and k.none_ok or (isinstance(got, int if k.kind == "int" else float)
                                             and not isinstance(got, bool) and math.isfinite(got))
        assert got is None or ((k.low is None or got >= k.low) and (k.high is None or got <= k.high))
    elif k.kind == "bool":
        assert isinstance(got, bool)
    assert normalise(out) == out  # normalising again changes nothing


def test_the_config_reference_is_generated_from_the_schema():
    text = (ROOT / "docs" / "config.md").read_text(encoding="utf-8")
    # generated: run `python -m benchmark.harness.schema` when this fails
    assert schema.doc_section(text) == schema.config_markdown()
    for k in (*SCHEMA, *FAMILY_KEYS, *METRIC_KEYS):
        assert f"| `{k.name}` |" in text
    assert "docs/config.md" in (ROOT / "README.md").read_text(encoding="utf-8")


# -- the command line: user errors in one line, before any job ---------------------------------------------------
def _cli(capsys, *args) -> tuple[int, str]:
    from benchmark.cli import main
    code = main(list(args))
    err = capsys.readouterr().err
    return code, err


@pytest.mark.parametrize("args, text", [
    (["--methods", "g2cbs", "nope"], "methods (--methods) = ['nope']: unknown method name(s); available: ["),
    (["-j", "1000000"], "jobs (-j/--jobs) = 1000000: at most "),
    (["--time-limit", "nan"], "time_limit (--time-limit) = nan: must be a finite number in (0, 86,400] s"),
    (["--time-limit", "-1"], "time_limit (--time-limit) = -1.0:"),
    (["-n", "-3"], "families.single.n (-n) = -3"),
    (["--family", "nope"], "unknown scenario family 'nope'"),
    (["--import", "no_such_module_for_uuvbench"], "imports (--import): ModuleNotFoundError"),
    (["--scheduler", "tcp://h:1"], "is read by backend = 'dask' only"),
])
def test_cli_user_errors_end_in_one_line_before_any_job(tmp_path, capsys, args, text):
    out = tmp_path / "run"
    code, err = _cli(capsys, "run", "--backend", "serial", "--family", "single", "-n", "1", "--no-progress",
                     "--out", str(out), *args)
    assert code == 1 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert text in err, err
    assert not out.exists()  # stopped before the run directory was touched


def test_cli_unwritable_out_and_missing_run_end_in_one_line(tmp_path, capsys):
    code, err = _cli(capsys, "run", "--methods", hm.POLYLINE, "--import", "helpers_methods", "--family", "single",
                     "-n", "1", "--backend", "serial", "--no-progress", "--out", "/proc/uuvbench-x")
    assert code == 1 and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert "RunDirError: --out /proc/uuvbench-x: cannot write there" in err
    for missing, why in ((tmp_path / "nothing", "is not a directory"), (tmp_path, "has no runs.parquet")):
        code, err = _cli(capsys, "report", str(missing))
        assert code == 1 and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
        assert f"uuvbench: report: {str(missing)!r} {why}" in err


def test_subsets_limit_methods_to_families_and_first_scenarios():
    from benchmark.harness.config import ConfigError, normalise
    from benchmark.harness.jobs import build_jobs, resolve_methods

    cfg = normalise({"methods": ["g2cbs", "dubins"], "families": {"paper": {}, "single": {"n": 5},
                                                                  "degenerate": {}},
                     "subsets": [{"methods": ["dubins"], "families": ["single", "paper"], "first": 2}]})
    jobs = build_jobs(cfg, resolve_methods(cfg))
    by = {}
    for j in jobs:
        by.setdefault((j.method, j.family), []).append(j.index)
    assert by[("g2cbs", "single")] == [0, 1, 2, 3, 4] and len(by[("g2cbs", "degenerate")]) > 2
    assert by[("dubins", "single")] == [0, 1] and by[("dubins", "paper")] == [0, 1]
    assert ("dubins", "degenerate") not in by
    # the same jobs keep their ids whether or not a subset cuts the others
    full = normalise({"methods": ["g2cbs", "dubins"], "families": {"paper": {}, "single": {"n": 5},
                                                                   "degenerate": {}}})
    ids = {j.job_id for j in build_jobs(full, resolve_methods(full))}
    assert {j.job_id for j in jobs} <= ids
    for bad, match in [([{"families": ["single"]}], "a subset is"),
                       ([{"methods": ["nope"]}], "not a registered method"),
                       ([{"methods": ["dubins"], "families": ["lawnmower"]}], "not families of this run"),
                       ([{"methods": ["dubins"], "first": -1}], "integer >= 0"),
                       ([{"methods": ["dubins"]}, {"methods": ["dubins"]}], "already in subsets"),
                       ("x", "list of tables")]:
        with pytest.raises(ConfigError, match=match):
            normalise({"methods": ["dubins"], "families": {"single": {"n": 2}}, "subsets": bad})
