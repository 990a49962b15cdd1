"""Provenance of a run: git state, package versions, platform, CPU, seeds, config, command line."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path as FsPath
from typing import Any

__all__ = ["provenance", "write_manifest", "read_manifest"]

_PACKAGES = ("uuvbench", "numpy", "scipy", "pandas", "matplotlib", "casadi", "cvxpy", "clarabel", "joblib",
             "dask", "distributed", "pyarrow", "threadpoolctl", "tqdm")


def _git(*args: str) -> str:
    root = FsPath(__file__).resolve().parents[2]
    try:
        return subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, timeout=10,
                              check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""


def _cpu() -> str:
    try:
        for line in FsPath("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def provenance() -> dict[str, Any]:
    versions = {}
    for p in _PACKAGES:
        try:
            versions[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            versions[p] = None
    # the run's own outputs under results/ do not make the code dirty; anything else does, and is listed
    status = _git("status", "--porcelain", "--", ".", ":(exclude)results")
    return {
        "git_sha": _git("rev-parse", "HEAD") or None,
        "git_dirty": bool(status),
        "git_dirty_files": [line.split(maxsplit=1)[-1] for line in (status or "").splitlines()][:50],
        "packages": versions,
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "cpu": _cpu(),
        "cpu_count": os.cpu_count(),
        "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "hostname": platform.node(),
    }


def write_manifest(path: str | os.PathLike, data: dict[str, Any]) -> None:
    p = FsPath(path)
    tmp = p.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=2, default=str, sort_keys=False))
    os.replace(tmp, p)


def read_manifest(run_dir: str | os.PathLike) -> dict[str, Any]:
    p = FsPath(run_dir) / "manifest.json"
    return json.loads(p.read_text()) if p.exists() else {}


def now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")
