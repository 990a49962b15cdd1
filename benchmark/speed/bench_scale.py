"""A 10,000-waypoint survey route planned by every registered method: status, plan time and memory.

    .venv/bin/python -m benchmark.speed.bench_scale [--methods NAME ...] [--waypoints 10000]

The route (``big_survey``): a lawnmower of 30 m lanes 10 m apart (200 km), two obstacles of safety radius
3 m on lanes 2001 and 5001, kappa_max 1 1/m. Each method runs in its own process (``python -c``): import,
``setup()``, then one ``plan()``, timed by ``time.perf_counter`` (wall) and ``time.process_time`` (CPU);
memory is the growth of the peak resident set (``resource.getrusage``) over the plan. The lane ends around
the obstacles (the waypoints within 60 m of one) are checked: the path passes each within the 90-degree
G2CBS corner cut plus the corridor (0.51 + 3 m), so no lane is skipped. The load average is printed: the
machine is shared, the times are upper bounds of an idle machine's.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import numpy as np

__all__ = ["big_survey", "lawnmower", "measure"]

_CHILD = """
import json, resource, sys, time
import numpy as np
from benchmark.speed.bench_scale import big_survey
from methods import get_method
sc = big_survey({n})
W = sc.waypoints
m = get_method({name!r})
m.setup()
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0, c0 = time.perf_counter(), time.process_time()
r = m.plan(sc)
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
out = dict(method={name!r}, status=r.status, message=r.message[:200], wall_s=wall, cpu_s=cpu,
           grew_mb=(after - before) / 1024.0)
if r.path is not None:
    near = [k for k in range(1, len(W) - 1) if min(np.hypot(*(W[k] - o.center)) for o in sc.obstacles) < 60.0]
    out.update(start=float(np.hypot(*(r.path.start - W[0]))), end=float(np.hypot(*(r.path.end - W[-1]))),
               n_near=len(near), miss=max(r.path.min_distance(W[k]) for k in near), n_pieces=len(r.path))
print(json.dumps(out))
"""


def lawnmower(n: int, lane: float = 30.0, spacing: float = 10.0) -> np.ndarray:
    """A survey route of ``n`` waypoints (m): lanes of ``lane`` m along +y/-y, ``spacing`` m apart in x."""
    pts = []
    for k in range((n + 1) // 2):
        x = k * spacing
        pts += [[x, 0.0], [x, lane]] if k % 2 == 0 else [[x, lane], [x, 0.0]]
    return np.array(pts[:n])


def big_survey(n: int = 10_000):
    """The scenario of this script (module docstring)."""
    from scenarios import Obstacle, Scenario

    W = lawnmower(n)
    i, j = min(5001, n - 2), min(2001, n - 2)
    return Scenario(W, [Obstacle([W[i][0] + 0.5, 15.0], 2.0, 1.0), Obstacle([W[j][0] - 0.3, 12.0], 2.0, 1.0)], 1.0,
                    name=f"survey-{n}")


def measure(name: str, n: int = 10_000, timeout: float = 900.0) -> dict:
    """One method's figures on ``big_survey(n)``, from a fresh process."""
    res = subprocess.run([sys.executable, "-c", _CHILD.format(n=n, name=name)], capture_output=True, text=True,
                         timeout=timeout, env={**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"})
    if res.returncode != 0:
        return {"method": name, "status": "crashed", "message": res.stderr[-500:]}
    return json.loads(res.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    from methods import available

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--methods", nargs="+", default=None)
    ap.add_argument("--waypoints", type=int, default=10_000)
    a = ap.parse_args(argv)
    print(f"load average before: {os.getloadavg()}")
    print("| method | status | wall (s) | CPU (s) | peak RSS growth (MB) | worst lane-end miss (m) |")
    print("|---|---|---:|---:|---:|---:|")
    for name in a.methods or available():
        r = measure(name, a.waypoints)
        print(f"| {name} | {r['status']} | {r.get('wall_s', float('nan')):.2f} | {r.get('cpu_s', float('nan')):.2f} "
              f"| {r.get('grew_mb', float('nan')):.1f} | {r.get('miss', float('nan')):.3f} |", flush=True)
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
