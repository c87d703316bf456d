"""Bounds of a sweep's values (a module of constants only, so that the CLI's help can show them cheaply)."""
from __future__ import annotations

MAX_TIME_LIMIT_S = 3600.0
"""Upper bound of ``time_limit_s`` (the planner time limit per phase) [s]: one hour."""
MAX_RUN_TIMEOUT_S = 86400.0
"""Upper bound of ``run_timeout_s`` (the per-run timeout) [s]: one day."""
MAX_JOBS = 1024
"""Most worker processes a sweep starts (local pool or Dask LocalCluster)."""
MAX_NAME_LEN = 100
"""Longest sweep name (it becomes a directory name)."""
