"""Where a benchmark ran: the repository's commit and local changes, library versions, the machine.

The figures depend on the code and the machine, so every benchmark result records them.
"""
from __future__ import annotations

import logging
import os
import platform
import subprocess
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)

REPOSITORY = Path(__file__).resolve().parents[1]
"""The source tree the benchmarks were imported from (the git repository in a checkout)."""
VERSIONED = {"ompl": "ompl", "toppra": "toppra", "pinocchio": "pin"}
"""Library -> the distribution whose version is recorded."""


def git_state(root: Path = REPOSITORY) -> dict:
    """``{"commit": sha or "?", "modified": [tracked files with local changes]}`` of the repository at ``root``."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True,
                              timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, timeout=10).stdout.split("\n")
    except (OSError, subprocess.SubprocessError) as exc:
        log.info("no git state for %s: %s", root, exc)
        return {"commit": "?", "modified": []}
    return {"commit": head, "modified": sorted(line[3:] for line in dirty if line.strip())}


def versions() -> dict:
    """``{library: version or "?"}`` of the libraries in ``VERSIONED``."""
    from importlib.metadata import version
    out = {}
    for mod, dist in VERSIONED.items():
        try:
            out[mod] = version(dist)
        except Exception:   # noqa: BLE001 (metadata only)
            out[mod] = "?"
    return out


def machine() -> dict:
    """``cpu_count``, ``python`` and ``numpy`` versions of this process."""
    return {"cpu_count": os.cpu_count(), "python": platform.python_version(), "numpy": np.__version__}


def loadavg() -> list[float]:
    """The 1, 5 and 15 minute load averages (``os.getloadavg``)."""
    return list(os.getloadavg())
