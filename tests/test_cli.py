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
    root = FsPath(__file__).resolve().parents[1] / "benchmark" / "configs"
    for f in ("default.toml", "smoke.toml"):
        cfg = config_from_args(build_parser().parse_args(["run", "--config", str(root / f)]))
        assert "paper" in cfg["families"] and cfg["methods"] == ["*"]
    default = config_from_args(build_parser().parse_args(["run", "--config", str(root / "default.toml")]))
    assert default["families"]["single"]["n"] == 500 and default["families"]["lawnmower"]["n"] == 100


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
    fake = types.ModuleType("benchmark.casefig")
    fake.plot_case = lambda name, file, methods="casefig default": calls.append((name, file, methods))
    monkeypatch.setitem(sys.modules, "benchmark.casefig", fake)
    out = str(tmp_path / "c.png")
    assert main(["case", "paper-I", "--plot", out, "--method", "g2cbs", "dubins"]) == 0
    assert calls == [("paper-I", out, ["g2cbs", "dubins"])]
    assert main(["case", "paper-II", "--plot", out]) == 0
    assert calls[-1] == ("paper-II", out, "casefig default")
