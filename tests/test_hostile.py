"""Hostile methods against the harness: one bad job never spoils another (issue 17).

Fault-injection methods (``plugins_faults``) run beside ``g2cbs`` and ``dubins``; their rows must be identical
to a run without them. The process pool's hard time limit, its crash attribution, workers that die with the
runner (``kill -9``) and the closing of an interrupted run (a real SIGINT) are tested on real processes.
"""

from __future__ import annotations

import json
import os
import shlex
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path as FsPath

import helpers_methods as hm
import pandas as pd
import plugins_faults as pf
import pytest

from benchmark.harness.runner import run
from benchmark.harness.timing import INTERRUPT, TimingSettings
from benchmark.harness.worker import WorkerSettings, run_job

TESTS = str(FsPath(__file__).resolve().parent)
ROOT = FsPath(TESTS).parent
#: columns that depend on the clock, the process or the dispatch, not on the computation
CLOCK = {"setup_time", "plan_time", "plan_time_min", "plan_time_first", "plan_time_warmup", "n_warmup", "n_timed",
         "metrics_time", "track_time", "host", "pid", "finished_at", "backend"}
ENV = dict(os.environ, PYTHONPATH=TESTS + os.pathsep + os.environ.get("PYTHONPATH", ""))


@pytest.fixture(autouse=True)
def _registered():
    hm.register_all()
    pf.register_all()
    yield
    pf.unregister_all()
    hm.unregister_all()


def _cfg(methods, **kw):
    base = {"methods": methods, "imports": ["helpers_methods", "plugins_faults"], "python_path": [TESTS],
            "backend": "process", "jobs": 2, "time_limit": 1.0, "families": {"single": {"n": 3}, "paper": {}},
            "timing": {"warmup": 1, "repeats": 2, "budget": 0.0, "grace": 0.3}}
    base.update(kw)
    return base


def _comparable(df):
    cols = sorted(c for c in df.columns if c not in CLOCK)
    return df.sort_values("job_id").reset_index(drop=True)[cols]


# -- the fault plugins are what they claim ------------------------------------------------------------------------
def test_the_native_spin_really_holds_the_gil_and_defers_sigalrm():
    """While ``spin_holding_gil`` runs, a ticking thread never runs and a SIGALRM handler runs only after it."""
    ticks, fired, stop = [], [], threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.005)

    th = threading.Thread(target=tick, daemon=True)
    th.start()
    time.sleep(0.05)
    old = signal.signal(signal.SIGALRM, lambda *a: fired.append(time.monotonic()))
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.02)
        t0 = time.monotonic()
        pf.spin_holding_gil(120_000_000)
        t1 = time.monotonic()
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, old)
        stop.set()
        th.join()
    assert t1 - t0 > 0.1, "the spin is too short to show anything"
    # the thread's tick in flight may land just after t0 (it held the GIL when the spin was called)
    assert [t for t in ticks if t0 + 0.05 < t < t1 - 0.01] == []
    assert len(fired) == 1 and fired[0] >= t1 - 1e-3


def test_a_method_base_exception_is_its_error_row_but_the_run_interrupt_is_not():
    settings = WorkerSettings(timing=TimingSettings(warmup=0, repeats=1, budget=0.0, time_limit=5.0))
    from benchmark.harness.jobs import Job

    def job(method):
        return Job(f"id-{method}", method, method, "{}", "single", 1, 0)

    for name, exc in (("fault-systemexit", "SystemExit"), ("fault-keyboard", "KeyboardInterrupt"),
                      ("fault-generatorexit", "GeneratorExit")):
        row = run_job(job(name), settings)
        assert row["status"] == "error" and row["message"].startswith(exc), row["message"]
        assert row["scenario"] == "single-00000" and row["kappa_max"] > 0
    INTERRUPT.set()  # as the runner does on SIGINT: now a KeyboardInterrupt is the run's, not the method's
    try:
        with pytest.raises(KeyboardInterrupt):
            run_job(job("fault-keyboard"), settings)
        assert run_job(job("fault-systemexit"), settings)["status"] == "error"
    finally:
        INTERRUPT.clear()


# -- isolation ------------------------------------------------------------------------------------------------------
def test_fault_plugins_beside_g2cbs_and_dubins_leave_their_rows_unchanged(tmp_path):
    """Every fault on every scenario, in chunks of 50 (so that faults share workers with the others): the rows
    of g2cbs and dubins equal those of a run without the faults, column by column (clock columns aside)."""
    t0 = time.perf_counter()
    fams = {"single": {"n": 5}}
    clean = run(_cfg(["g2cbs", "dubins"], families=fams), tmp_path / "clean", progress=False)
    hostile = run(_cfg(["g2cbs", "dubins", *pf.NAMES], families=fams, chunk=50), tmp_path / "hostile",
                  progress=False)
    wall = time.perf_counter() - t0
    a = pd.read_parquet(tmp_path / "clean" / "runs.parquet")
    b = pd.read_parquet(tmp_path / "hostile" / "runs.parquet")
    n_sc = 5
    assert clean.exit_code == 0 and len(a) == 2 * n_sc and (a["status"] == "ok").sum() >= n_sc
    assert hostile.exit_code == 2 and len(b) == (2 + len(pf.NAMES)) * n_sc and b["job_id"].is_unique
    # values compared, not the column dtypes (a flag column is object, not bool, in a table with rows
    # without a path)
    pd.testing.assert_frame_equal(_comparable(a), _comparable(b[b["method"].isin(["g2cbs", "dubins"])]),
                                  check_dtype=False)
    by = b.set_index("method")
    expect = {"fault-exit": ("crashed", "died on this job during plan: exited with code 3"),
              "fault-signal": ("crashed", "killed by signal SIGSEGV (11)"),
              "fault-systemexit": ("error", "SystemExit: 3"),
              "fault-keyboard": ("error", "KeyboardInterrupt: raised by the method"),
              "fault-generatorexit": ("error", "GeneratorExit"),
              "fault-nan": ("error", "the method returned an ok path that cannot be graded: piece 0 (_NanPiece) "
                                     "has a non-finite"),
              "fault-gil": ("timeout", "plan exceeded the 1.0 s limit (the in-process limit could not stop it; "
                                       "worker replaced, killed after")}
    for name, (status, text) in expect.items():
        assert (by.loc[name, "status"] == status).all(), (name, by.loc[name, ["status", "message"]])
        assert by.loc[name, "message"].str.contains(text, regex=False).all(), (name, by.loc[name, "message"])
    gap = by.loc["fault-gap"]
    assert (gap["status"] == "ok").all() and gap["max_position_gap"].to_numpy() == pytest.approx(5.0, abs=1e-9)
    from benchmark.metrics.validity import valid_mask
    assert not valid_mask(b[b["method"].isin(["fault-gap", "fault-nan"])]).any()
    man = json.loads((tmp_path / "hostile" / "manifest.json").read_text())
    assert man["status"] == "complete" and man["counts"]["crashed"] == 2 * n_sc
    # the worker's pid, not the runner's, on the rows of the jobs it died on or was killed for
    lethal = b["method"].isin(["fault-exit", "fault-signal", "fault-gil"])
    assert not (b.loc[lethal, "pid"] == os.getpid()).any() and b.loc[lethal, "pid"].nunique() == 3 * n_sc
    assert wall < 90, f"took {wall:.0f} s"


def test_a_2s_limit_ends_native_code_holding_the_gil_within_limit_plus_grace(tmp_path):
    cfg = _cfg(["fault-gil"], jobs=1, time_limit=2.0, families={"single": {"n": 1}},
               timing={"warmup": 0, "repeats": 1, "budget": 0.0, "grace": 0.5})
    t0 = time.perf_counter()
    s = run(cfg, tmp_path, progress=False)
    wall = time.perf_counter() - t0
    row = pd.read_parquet(tmp_path / "runs.parquet").iloc[0]
    assert s.exit_code == 2 and row["status"] == "timeout"
    held = float(row["message"].split("killed after ")[1].split(" s")[0])
    # measured by the runner from the worker's announcement of the call to the kill
    assert 2.5 <= held <= 2.5 + 0.75, row["message"]
    assert wall < held + 15  # worker start-up and the run's own costs besides


def test_workers_dying_at_start_up_stop_the_run_with_a_clear_error(tmp_path):
    from benchmark.harness.pool import ProcessPool, WorkerStartError

    settings = WorkerSettings()
    rows = []
    pool = ProcessPool(2, settings, rows.extend, python="/bin/false")
    from benchmark.harness.jobs import Job
    with pytest.raises(WorkerStartError, match="died at start-up .* exited with code 1"):
        pool.run([[Job("a", hm.POLYLINE, hm.POLYLINE, "{}", "single", 1, 0)]])
    assert rows == [] and pool.started >= 3


def test_a_method_a_script_registers_runs_in_the_workers(tmp_path):
    """As with multiprocessing's spawn, the workers run the runner's main script (as ``__mp_main__``, so its
    ``if __name__ == "__main__":`` part does not run again) to find the methods it registers."""
    script = tmp_path / "my_study.py"
    script.write_text(
        "import sys\n"
        "import methods\n"
        "from methods import Method, PlanResult\n"
        "from methods.geometry import Path\n"
        "from benchmark.harness.runner import run\n\n"
        "@methods.register\n"
        "class Mine(Method):\n"
        "    name = 'script-polyline'\n\n"
        "    def _plan(self, scenario):\n"
        "        return PlanResult('ok', Path.from_polyline(scenario.waypoints), 'from a script')\n\n"
        "if __name__ == '__main__':\n"
        "    s = run({'methods': ['script-polyline'], 'families': {'single': {'n': 3}}, 'jobs': 2,\n"
        "             'backend': 'process'}, sys.argv[1], progress=False)\n"
        "    sys.exit(s.exit_code)\n")
    r = subprocess.run([sys.executable, str(script), str(tmp_path / "run")], cwd=tmp_path, env=ENV,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    df = pd.read_parquet(tmp_path / "run" / "runs.parquet")
    assert len(df) == 3 and (df["status"] == "ok").all() and (df["message"] == "from a script").all()


# -- processes that outlive the run -----------------------------------------------------------------------------
def _descendants(pid: int) -> set[int]:
    """Every live (not zombie) descendant of ``pid``, from /proc."""
    parent: dict[int, int] = {}
    for d in FsPath("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        if fields[0] != "Z":
            parent[int(d.name)] = int(fields[1])
    out, frontier = set(), {pid}
    while frontier:
        frontier = {c for c, p in parent.items() if p in frontier} - out
        out |= frontier
    return out


def _alive(pid: int) -> bool:
    try:
        return (FsPath("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _start_cli(out: FsPath, methods: list[str], *extra: str) -> subprocess.Popen:
    args = ["run", *(["--methods", *methods] if methods else []), "--import", "helpers_methods", "plugins_faults",
            "--family", "single", "-j", "2", "--seed", "3", "--out", str(out), "--no-progress", *extra]
    return subprocess.Popen([sys.executable, "-m", "benchmark.cli", *args], cwd=ROOT, env=ENV, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_kill_9_of_the_main_process_leaves_no_worker_behind(tmp_path):
    """One worker spins in native code holding the GIL (no thread of it can run), the other sleeps in plan:
    after SIGKILL of the runner, every process it started is gone within a few seconds."""
    proc = _start_cli(tmp_path / "run", [hm.SLOW, "fault-gil"], "-n", "40", "--time-limit", "60")
    try:
        deadline, kids = time.monotonic() + 60, set()
        while time.monotonic() < deadline and len(kids) < 2:
            kids = _descendants(proc.pid)
            time.sleep(0.1)
        assert len(kids) >= 2, "the run did not start its workers"
        time.sleep(3.0)  # both workers busy: one of them inside the GIL-holding spin
        kids = _descendants(proc.pid)
        assert proc.poll() is None
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.communicate()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(_alive(k) for k in kids):
        time.sleep(0.1)
    assert not [k for k in kids if _alive(k)]


def test_sigint_closes_the_run_honestly_and_its_resume_command_finishes_it(tmp_path):
    out, cfg = tmp_path / "run", tmp_path / "slow.toml"
    # 60 jobs of 0.1 s on 2 workers: about 3 s of work, the first shard written after 2 s
    cfg.write_text(f'methods = []\n[[variants]]\nmethod = "{hm.SLOW}"\nparams = {{ delay = 0.1 }}\n')
    proc = _start_cli(out, [], "--config", str(cfg), "-n", "60")
    try:
        deadline = time.monotonic() + 60
        while not list((out / "shards").glob("shard-*.parquet")) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert proc.poll() is None, "the run finished before it could be interrupted"
        kids = _descendants(proc.pid)
        os.kill(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    rows = pd.concat([pd.read_parquet(f) for f in (out / "shards").glob("shard-*.parquet")])
    k = rows["job_id"].nunique()
    assert 0 < k < 60 and not (out / "runs.parquet").exists()
    line = [x for x in err.splitlines() if "interrupted" in x][-1]
    assert f"{k} of 60 rows written" in line and f"{60 - k} missing" in line
    man = json.loads((out / "manifest.json").read_text())
    assert man["status"] == "interrupted" and man["n_rows"] == k and man["n_missing"] == 60 - k
    assert not [p for p in kids if _alive(p)]
    resume = [x for x in err.splitlines() if "continue with: " in x][-1].split("continue with: ", 1)[1]
    argv = shlex.split(resume)
    assert argv[:2] == ["uuvbench", "run"] and argv[-1] == "--resume"
    from benchmark.cli import main
    assert main(argv[1:]) == 0
    df = pd.read_parquet(out / "runs.parquet")
    assert len(df) == 60 and df["job_id"].is_unique and (df["status"] == "ok").all()
    kept = df.set_index("job_id").loc[rows["job_id"], "finished_at"]
    assert list(kept) == list(rows["finished_at"])  # the rows written before the interrupt were kept
