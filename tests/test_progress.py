"""Progress: a bar on a terminal, a line every few seconds elsewhere (done, rate, time left); report stages."""

from __future__ import annotations

import io
import re

import helpers_methods as hm
import pytest

from benchmark.harness.progress import Progress, is_terminal, stage
from benchmark.harness.runner import run


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


class Tty(io.StringIO):
    def isatty(self):
        return True


def test_off_a_terminal_a_line_every_interval_with_rate_and_time_left():
    out, clock = io.StringIO(), Clock()
    p = Progress(100, "uuvbench run", stream=out, interval=5.0, clock=clock)
    assert not p.tty
    for _ in range(40):  # 40 jobs over 8 s: 5 jobs/s
        clock.t += 0.2
        p.update()
    lines = out.getvalue().splitlines()
    assert len(lines) == 1  # at 5 s (25 jobs); the next is due at 10 s
    assert lines[0].startswith("uuvbench run: 25/100 jobs (25%), 5 jobs/s, 00:15 left")
    for _ in range(60):
        clock.t += 0.2
        p.update()
    p.close()
    p.close()  # idempotent
    lines = out.getvalue().splitlines()
    assert [int(re.search(r": (\d+)/100", x).group(1)) for x in lines] == [25, 50, 75, 100]
    assert lines[-1] == "uuvbench run: 100/100 jobs in 00:20, 5 jobs/s"


def test_on_a_terminal_tqdm_draws_a_bar_and_disabled_prints_nothing():
    tty = Tty()
    assert is_terminal(tty) and not is_terminal(io.StringIO())
    with Progress(10, "x", stream=tty, unit="page") as p:
        p.update(10)
    assert "\r" in tty.getvalue() and "10/10" in tty.getvalue() and "page" in tty.getvalue()
    quiet = io.StringIO()
    with Progress(10, "x", stream=quiet, enabled=False) as p:
        p.update(3)
    assert quiet.getvalue() == "" and p.done == 3
    with pytest.raises(ValueError, match="non-negative integer"):
        Progress(-1, "x")


def test_stage_prints_start_and_duration():
    out, clock = io.StringIO(), Clock()
    with stage("tables", stream=out, clock=clock):
        clock.t += 1.25
    assert out.getvalue().splitlines() == ["uuvbench report: tables ...", "uuvbench report: tables done in 1.25 s"]


def test_a_run_into_a_file_reports_its_jobs(tmp_path, capfd):
    hm.register_all()
    try:
        cfg = {"imports": ["helpers_methods"], "methods": [hm.POLYLINE], "backend": "serial",
               "families": {"single": {"n": 7}}, "timing": {"warmup": 0, "repeats": 1, "budget": 0.0}}
        run(cfg, tmp_path / "r", progress=True)
    finally:
        hm.unregister_all()
    err = capfd.readouterr().err  # pytest's captured stderr is not a terminal
    assert re.search(r"uuvbench run: 7/7 jobs in \d\d:\d\d", err)
