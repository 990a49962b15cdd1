"""The ``uuvbench`` command line: verbs, flags over config, exit codes."""

from __future__ import annotations

import sys
import types
from pathlib import Path as FsPath

import helpers_methods as hm
import pandas as pd
import pytest

from benchmark.cli import build_parser, config_from_args, main

TESTS = str(FsPath(__file__).resolve().parent)


@pytest.fixture(autouse=True)
def _registered():
    hm.register_all()
    yield
    hm.unregister_all()


def test_list_shows_methods_parameters_and_families(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "g2cbs-paper" in out and "degenerate" in out and "kappa_set" in out
    assert f"{hm.POLYLINE}" in out and "scale = 1.0" in out and "one obstacle only" in out and "promises G2" in out
    from benchmark.metrics import registry
    for g in registry.groups():  # every metric group, with what it decides
        assert f"  {g.name}: {g.doc}" in out
    assert "curvature against kappa_max [decides validity: kappa]" in out and "max_kappa (1/m)" in out
    assert "[decides validity: gap, corner]" in out and "[decides validity: route]" in out


def test_flags_override_the_config_file(tmp_path):
    cfg_file = tmp_path / "c.toml"
    cfg_file.write_text('seed = 9\njobs = 1\nmethods = ["g2cbs"]\n[families.single]\nn = 7\n'
                        '[families.single.params]\nkappa_set = [0.25]\n[families.paper]\n')
    args = build_parser().parse_args(["run", "--config", str(cfg_file)])
    cfg = config_from_args(args)
    assert cfg["seed"] == 9 and cfg["families"]["single"] == {"n": 7, "params": {"kappa_set": [0.25]}}
    args = build_parser().parse_args(["run", "--config", str(cfg_file), "--seed", "4", "-n", "3", "-j", "2",
                                      "--family", "single", "lawnmower", "--methods", "dubins", "--track",
                                      "--backend", "dask", "--time-limit", "2.5"])
    cfg = config_from_args(args)
    assert cfg["seed"] == 4 and cfg["jobs"] == 2 and cfg["backend"] == "dask" and cfg["track"]
    assert set(cfg["families"]) == {"single", "lawnmower"} and cfg["families"]["lawnmower"]["n"] == 3
    assert cfg["families"]["single"]["params"] == {"kappa_set": [0.25]} and cfg["families"]["single"]["n"] == 3
    assert cfg["methods"] == ["dubins"] and cfg["time_limit"] == 2.5


def test_shipped_configs_parse():
    import tomllib

    root = FsPath(__file__).resolve().parents[1] / "benchmark" / "configs"
    for f in ("default.toml", "smoke.toml"):
        cfg = config_from_args(build_parser().parse_args(["run", "--config", str(root / f)]))
        assert "paper" in cfg["families"] and cfg["methods"] == ["*"]
    for f in ("default.toml", "smoke.toml", "large.toml", "peers.toml"):
        raw = tomllib.loads((root / f).read_text(encoding="utf-8"))
        cfg = config_from_args(build_parser().parse_args(["run", "--config", str(root / f)]))
        # every family and n of the file reaches the run as written
        assert set(cfg["families"]) == set(raw["families"]), f
        for name, spec in raw["families"].items():
            if "n" in spec:
                assert cfg["families"][name]["n"] == spec["n"], (f, name)
        assert cfg["backend"] == raw.get("backend", "process") and len(cfg["subsets"]) == len(raw.get("subsets", []))


def test_exit_codes(tmp_path, capsys):
    base = ["run", "--import", "helpers_methods", "--family", "single", "-n", "2", "--backend", "serial",
            "--no-progress"]
    assert main([*base, "--methods", hm.POLYLINE, "--out", str(tmp_path / "ok")]) == 0
    assert main([*base, "--methods", hm.POLYLINE, hm.RAISES, "--out", str(tmp_path / "some")]) == 2
    assert "error or timeout" in capsys.readouterr().err
    assert main(["run", "--config", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "x")]) == 1
    err = capsys.readouterr().err
    assert "missing.toml" in err and "Traceback" not in err  # a clear message, not a traceback
    assert main(["run", "--no-such-flag"]) == 1  # usage errors are exit 1, never 2 ("some jobs failed")
    assert main(["report", str(tmp_path / "some")]) == 0
    assert (tmp_path / "some" / "summary.md").exists()
    assert main(["report", str(tmp_path / "nothing-here")]) == 1
    # rerun with --resume: nothing left to do, same table
    before = pd.read_parquet(tmp_path / "ok" / "runs.parquet")
    assert main([*base, "--methods", hm.POLYLINE, "--out", str(tmp_path / "ok"), "--resume"]) == 0
    assert "0 of 2 jobs run" in capsys.readouterr().out
    after = pd.read_parquet(tmp_path / "ok" / "runs.parquet")
    assert list(after["finished_at"]) == list(before["finished_at"])


def test_retry_failed_reruns_only_error_rows(tmp_path, capsys):
    base = ["run", "--import", "helpers_methods", "--family", "single", "-n", "2", "--backend", "serial",
            "--no-progress", "--methods", hm.POLYLINE, hm.RAISES, "--out", str(tmp_path)]
    assert main(base) == 2
    assert main([*base, "--resume", "--retry-failed"]) == 2
    assert "2 of 4 jobs run" in capsys.readouterr().out.splitlines()[-1]
    df = pd.read_parquet(tmp_path / "runs.parquet")
    assert len(df) == 4 and df["job_id"].is_unique


def test_case_verb_calls_casefig_plot_case(tmp_path, monkeypatch):
    calls = []
    fake = types.ModuleType("benchmark.report.casefig")
    fake.plot_case = lambda name, file, methods="casefig default": calls.append((name, file, methods))
    monkeypatch.setitem(sys.modules, "benchmark.report.casefig", fake)
    out = str(tmp_path / "c.png")
    assert main(["case", "paper-I", "--plot", out, "--method", "g2cbs", "dubins"]) == 0
    assert calls == [("paper-I", out, ["g2cbs", "dubins"])]
    assert main(["case", "paper-II", "--plot", out]) == 0
    assert calls[-1] == ("paper-II", out, "casefig default")


def test_a_plugin_family_runs_through_uuvbench_run_list_and_report(tmp_path, capsys):
    """Adding a family = one module that registers it (here a plugin named by --import): the config, -n, job
    expansion, the worker processes, `list` and the figures read it from the registry."""
    import json

    import plugins_bench

    from scenarios import make_scenario

    plugins_bench.unregister_all()
    sys.modules.pop("plugins_bench")  # as in a fresh process: only importing it registers the family
    try:
        out = tmp_path / "run"
        cfg_file = tmp_path / "c.toml"
        cfg_file.write_text(f"python_path = [{TESTS!r}]\nbackend = 'process'\njobs = 2\n")
        args = ["run", "--config", str(cfg_file), "--methods", hm.POLYLINE, "g2cbs", "--family", "toy-line",
                "--seed", "4", "--no-progress", "--out", str(out)]
        assert main(args) == 1  # not registered yet: a clear error naming the known families
        err = capsys.readouterr().err
        assert "unknown scenario family 'toy-line'" in err and "degenerate" in err and "Traceback" not in err
        assert main([*args, "-n", "3", "--import", "helpers_methods", "plugins_bench"]) == 0
        df = pd.read_parquet(out / "runs.parquet")
        assert len(df) == 6 and set(df["family"]) == {"toy-line"} and set(df["index"]) == {0, 1, 2}
        for _, r in df.iterrows():  # each row's scenario is the registry's scenario of that (seed, index)
            sc = make_scenario("toy-line", 4, int(r["index"]))
            assert r["scenario"] == sc.name and r["route_length"] == sc.route_length == 60.0
            assert r["meta_toy_offset"] == sc.meta["toy_offset"] and r["scenario_seed"] == sc.meta["scenario_seed"]
        assert (df.loc[df["method"] == hm.POLYLINE, "status"] == "ok").all()
        assert len(set(df["pid"])) >= 1 and set(df["backend"]) == {"process"}
        # the family's default n when --family names it without -n
        cfg = config_from_args(build_parser().parse_args(["run", "--family", "toy-line"]))
        assert cfg["families"] == {"toy-line": {"n": sys.modules["plugins_bench"].TOY_FAMILY.default_n}}
        assert main(["list"]) == 0
        assert "toy-line: one straight leg blocked by one obstacle (test plugin); random; parameters length=60.0, " \
               "radius=4.0" in capsys.readouterr().out
        # the report, in a fresh process, imports the run's plugins and draws the family's scenarios
        import subprocess
        rep = subprocess.run([sys.executable, "-m", "benchmark.cli", "report", str(out)], capture_output=True,
                             text=True, cwd=FsPath(TESTS).parent, timeout=300)
        assert rep.returncode == 0 and "warning" not in rep.stderr, rep.stderr
        assert (out / "paths_overlay.png").stat().st_size > 0 and "toy-line" in (out / "summary.md").read_text()
        assert json.loads((out / "manifest.json").read_text())["config"]["families"] == {"toy-line": {"n": 3}}
    finally:
        sys.modules.get("plugins_bench", plugins_bench).unregister_all()
