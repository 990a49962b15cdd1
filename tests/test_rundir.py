"""Run directories: an earlier run needs --resume or --force; two runs into one directory at once are refused."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path as FsPath

import helpers_methods as hm
import pandas as pd
import pytest

from benchmark.cli import main
from benchmark.harness.rundir import LOCK_NAME, RunDirError, RunLock, prepare
from benchmark.harness.runner import run

TESTS = str(FsPath(__file__).resolve().parent)
ROOT = FsPath(TESTS).parent
BASE = ["run", "--import", "helpers_methods", "--family", "single", "-n", "2", "--backend", "serial", "--no-progress",
        "--methods", hm.POLYLINE]


@pytest.fixture(autouse=True)
def _registered():
    hm.register_all()
    yield
    hm.unregister_all()


def test_an_existing_run_needs_resume_or_force(tmp_path, capsys):
    out = tmp_path / "r"
    assert main([*BASE, "--out", str(out)]) == 0
    assert main(["report", str(out), "--no-progress"]) == 0
    old = pd.read_parquet(out / "runs.parquet")
    (out / "notes.txt").write_text("mine")  # not the run's: never deleted
    capsys.readouterr()
    assert main([*BASE, "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "already holds a run: pass --resume to continue it, --force" in err and "Traceback" not in err
    assert (out / "summary.md").exists()  # refused before anything was touched
    assert main([*BASE, "--out", str(out), "--resume", "--force"]) == 1
    assert "exclude each other" in capsys.readouterr().err
    # --force: the old rows, summary, tables, figures and pages are gone, then a new run is written
    assert main([*BASE, "--out", str(out), "--force", "--seed", "77"]) == 0
    for gone in ("summary.md", "summary.html", "table_methods.csv", "plan_time_box.png", "scenarios"):
        assert not (out / gone).exists(), gone
    new = pd.read_parquet(out / "runs.parquet")
    assert set(new["finished_at"]).isdisjoint(old["finished_at"]) and (out / "notes.txt").read_text() == "mine"
    assert not (out / LOCK_NAME).exists()
    # --resume keeps the rows and removes the now stale report
    assert main(["report", str(out), "--no-progress", "--no-figures"]) == 0
    assert main([*BASE, "--out", str(out), "--resume", "--seed", "77"]) == 0
    assert not (out / "summary.md").exists()
    assert list(pd.read_parquet(out / "runs.parquet")["finished_at"]) == list(new["finished_at"])


def test_an_empty_or_foreign_directory_is_not_a_run(tmp_path):
    (tmp_path / "x.txt").write_text("")
    prepare(tmp_path)  # no run there: nothing to refuse, nothing deleted
    assert (tmp_path / "x.txt").exists()
    f = tmp_path / "file"
    f.write_text("")
    cfg = {"methods": [hm.POLYLINE], "imports": ["helpers_methods"], "backend": "serial",
           "families": {"single": {"n": 1}}}
    with pytest.raises(RunDirError, match="is a file"):
        run(cfg, f, progress=False)
    with pytest.raises(RunDirError, match="cannot write there"):
        run(cfg, "/proc/uuvbench-test/x", progress=False)


def test_a_live_lock_refuses_and_a_stale_one_is_taken_over(tmp_path, capsys):
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        import socket
        (tmp_path / LOCK_NAME).write_text(json.dumps({"pid": sleeper.pid, "host": socket.gethostname(),
                                                      "started": "then"}))
        with pytest.raises(RunDirError, match=f"another uuvbench run \\(pid {sleeper.pid}"):
            RunLock(tmp_path).acquire()
    finally:
        sleeper.kill()
        sleeper.wait()
    with RunLock(tmp_path) as lock:  # its pid is gone now: a stale lock
        assert json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == os.getpid() and lock.held
    assert "taking over" in capsys.readouterr().err and not (tmp_path / LOCK_NAME).exists()


def test_two_runs_into_one_directory_at_once(tmp_path):
    """The first run waits (plugins_wait) until the second has been refused, then completes."""
    out, release = tmp_path / "r", tmp_path / "release"
    args = ["run", "--import", "plugins_wait", "--family", "single", "-n", "3", "--backend", "serial",
            "--no-progress", "--methods", "test-wait-file", "--out", str(out)]
    env = dict(os.environ, PYTHONPATH=TESTS + os.pathsep + os.environ.get("PYTHONPATH", ""),
               UUVBENCH_TEST_RELEASE=str(release))
    first = subprocess.Popen([sys.executable, "-m", "benchmark.cli", *args], cwd=ROOT, env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not (out / LOCK_NAME).exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        assert first.poll() is None and (out / LOCK_NAME).exists(), "the first run did not start"
        for extra in (["--resume"], ["--force"]):  # refused whatever the flags: nothing is touched
            second = subprocess.run([sys.executable, "-m", "benchmark.cli", *args, *extra], cwd=ROOT, env=env,
                                    capture_output=True, text=True, timeout=120)
            assert second.returncode == 1 and "another uuvbench run" in second.stderr, second.stderr
            assert "Traceback" not in second.stderr
        assert first.poll() is None  # still waiting for the release file: the refusals were not races
        release.write_text("")
        _, err = first.communicate(timeout=120)
    finally:
        release.write_text("")
        first.kill()
    assert first.returncode == 0, err
    man = json.loads((out / "manifest.json").read_text())
    assert man["status"] == "complete" and len(pd.read_parquet(out / "runs.parquet")) == 3
    assert not (out / LOCK_NAME).exists()
