"""The HTML report as a person uses it, in headless Chromium (Debian's ``chromium`` and ``chromium-driver``,
driven by selenium): summary.html renders with its figures and no script error, a table sorts on a header
click (both ways, missing values last), the family filter hides rows, a figure click without a page shows
the ``uuvbench show`` command, and a scenario link opens the scenario's page with its figures and metrics.
Screenshots of both pages are taken (kept in ``$UUVBENCH_SCREENSHOTS`` when set).

``make test`` installs the browser (``make browser-deps``) and sets ``UUVBENCH_REQUIRE_BROWSER=1``: there a
missing browser fails the test. Elsewhere the test is skipped with the reason and the command that fixes it.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path as FsPath

import helpers_methods as hm
import matplotlib.image as mpimg
import numpy as np
import pytest

from benchmark.harness.runner import run
from benchmark.report import write_report

TESTS = str(FsPath(__file__).resolve().parent)
CHROMIUM, DRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--disable-quic", "--window-size=1400,1100")


def _missing() -> str:
    gone = [p for p in (CHROMIUM, DRIVER) if not os.access(p, os.X_OK)]
    try:
        import selenium  # noqa: F401
    except ImportError:
        gone.append("the selenium package (pip install -e '.[dev]')")
    return ", ".join(gone)


@pytest.fixture(scope="module")
def browser():
    missing = _missing()
    if missing:
        msg = f"the browser test needs {missing}: run `make browser-deps` (apt-get install chromium chromium-driver)"
        if os.environ.get("UUVBENCH_REQUIRE_BROWSER") == "1":
            pytest.fail(msg)
        pytest.skip(msg)
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="uuvbench-chromium-")
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for f in (*FLAGS, f"--user-data-dir={profile}"):
        opts.add_argument(f)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(DRIVER), options=opts)
    driver.set_page_load_timeout(60)
    yield driver
    driver.quit()
    shutil.rmtree(profile, ignore_errors=True)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    hm.register_all()
    out = tmp_path_factory.mktemp("browser") / "run"
    cfg = {"imports": ["helpers_methods"], "python_path": [TESTS], "methods": [hm.POLYLINE, "g2cbs"],
           "backend": "serial", "families": {"paper": {}, "single": {"n": 3}},
           "timing": {"warmup": 0, "repeats": 1, "budget": 0.0}}
    run(cfg, out, progress=False)
    write_report(out, figures=False)
    yield out
    hm.unregister_all()


def _wait(driver, css: str, timeout: float = 20.0):
    from selenium.webdriver.common.by import By

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found = driver.find_elements(By.CSS_SELECTOR, css)
        if found:
            return found
        time.sleep(0.1)
    raise AssertionError(f"{css!r} did not appear within {timeout} s on {driver.current_url}")


def _errors(driver) -> list[str]:
    return [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def _shot(driver, path: FsPath) -> None:
    driver.save_screenshot(str(path))
    img = mpimg.imread(path)
    assert img.shape[0] > 500 and img.shape[1] > 1000 and float(np.std(img[..., :3])) > 0.05, "a blank screenshot"
    keep = os.environ.get("UUVBENCH_SCREENSHOTS")
    if keep:
        FsPath(keep).mkdir(parents=True, exist_ok=True)
        shutil.copy(path, FsPath(keep) / path.name)


def _column(driver, table_css: str, j: int) -> list[float]:
    from selenium.webdriver.common.by import By

    vals = []
    for td in driver.find_elements(By.CSS_SELECTOR, f"{table_css} tbody tr td:nth-child({j + 1})"):
        text = td.text.split(" ")[0]
        vals.append(float("nan") if text in ("–", "") else float(text))
    return vals


def test_summary_sorts_filters_and_opens_a_scenario_page(browser, report, tmp_path):
    from selenium.webdriver.common.by import By

    d = browser
    d.get((report / "summary.html").as_uri())
    _wait(d, "#t-methods tbody tr")
    _wait(d, "#fig-tradeoff .main-svg")  # plotly drew from the shared offline bundle
    assert d.title == "uuvbench run summary" and _errors(d) == []
    _shot(d, tmp_path / "summary.png")

    # sort the methods table on "plan median": ascending, then descending; missing values stay last
    heads = d.find_elements(By.CSS_SELECTOR, "#t-methods thead th")
    j = next(i for i, h in enumerate(heads) if h.text.startswith("plan median"))
    n_rows = len(d.find_elements(By.CSS_SELECTOR, "#t-methods tbody tr"))
    heads[j].click()
    assert heads[j].get_attribute("aria-sort") == "ascending"
    up = _column(d, "#t-methods", j)
    finite = [v for v in up if not np.isnan(v)]
    assert len(up) == n_rows > 2 and finite == sorted(finite) and finite[0] < finite[-1]
    assert all(np.isnan(v) for v in up[len(finite):])
    heads[j].click()
    assert heads[j].get_attribute("aria-sort") == "descending"
    down = [v for v in _column(d, "#t-methods", j) if not np.isnan(v)]
    assert down == sorted(finite, reverse=True)

    # the family filter: unchecking "single" hides its rows in every table, checking it shows them again
    box = d.find_element(By.CSS_SELECTOR, '#ub-filters fieldset[data-key="family"] input[value="single"]')
    box.click()
    fam_col = [h.text for h in heads].index("family")
    fams = {td.text for td in d.find_elements(By.CSS_SELECTOR, f"#t-methods tbody td:nth-child({fam_col + 1})")}
    assert fams == {"paper"}
    count = d.find_element(By.CSS_SELECTOR, "#t-rows .ub-count").text
    assert count.startswith(f"{2 * 5} of {2 * 8} rows shown")  # 2 methods x 5 paper cases of 2 x (5 + 3)
    box.click()
    assert len(d.find_elements(By.CSS_SELECTOR, "#t-methods tbody tr")) == n_rows

    # a figure point of a scenario without a page says the command that makes one
    d.execute_script("document.getElementById('fig-tradeoff').emit('plotly_click', "
                     "{points: [{customdata: [null, 'single-00001']}]});")
    msg = d.find_element(By.ID, "fig-tradeoff-msg")
    assert msg.is_displayed() and msg.text.endswith(f"uuvbench show {report} single-00001")

    # a scenario link opens its page: route, paths and curvature drawn, the metrics side by side
    link = next(a for a in d.find_elements(By.CSS_SELECTOR, "#t-pages a") if a.text == "paper-I")
    link.click()
    _wait(d, "#fig-kappa .main-svg")
    assert d.title.startswith("paper-I") and d.current_url.endswith("/scenarios/paper-I.html")
    legend = {t.text for t in d.find_elements(By.CSS_SELECTOR, "#fig-scene .legendtext")}
    assert {"route", "g2cbs", hm.POLYLINE} <= legend
    metrics = d.find_elements(By.CSS_SELECTOR, "#metrics tbody tr")
    assert len(metrics) > 10 and metrics[0].text.split()[0] == "status"
    assert _errors(d) == []
    _shot(d, tmp_path / "scenario-paper-I.png")
