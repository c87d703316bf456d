"""cProfile of ``solve_lift`` on the reference task: the top functions by cumulative and by own time."""
from __future__ import annotations

import cProfile
import io
import pstats
from pathlib import Path

from torso_planner.tasks.lift import solve_lift

from benchmarks.bench_tasks import reference_task

TOP = 15
"""Rows of each ranking."""
_REPOSITORY = str(Path(__file__).resolve().parents[2]) + "/"


def short_name(fname: str) -> str:
    """A profile file name relative to site-packages or the repository."""
    for marker in ("/site-packages/", _REPOSITORY):
        if marker in fname:
            return fname.split(marker, 1)[1]
    return fname


def profile_lifts(calls: int, top: int = TOP) -> dict:
    """Profile ``calls`` solve_lift calls of the reference task (after one warm-up call).

    Returns:
        ``calls``, ``task``, ``total_s`` (profiled seconds), ``top_cumulative`` (function, ncalls,
        tottime_ms, cumtime_ms, cum_per_call_ms, cum_pct), ``top_tottime`` (function, ncalls,
        tottime_ms) and pstats' own ``text``.
    """
    task = reference_task()
    solve_lift(task)                                    # warm-up
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(calls):
        solve_lift(task)
    prof.disable()
    st = pstats.Stats(prof)
    total = max(st.total_tt, 1e-12)
    rows = []
    for (fname, line, func), (cc, nc, tt, ct, _) in sorted(st.stats.items(), key=lambda kv: -kv[1][3]):
        rows.append({"function": f"{short_name(fname)}:{line}({func})", "ncalls": nc, "tottime_ms": tt * 1e3,
                     "cumtime_ms": ct * 1e3, "cum_per_call_ms": ct / calls * 1e3, "cum_pct": 100.0 * ct / total})
        if len(rows) >= top:
            break
    by_tot = []
    for (fname, line, func), (cc, nc, tt, ct, _) in sorted(st.stats.items(), key=lambda kv: -kv[1][2])[:top]:
        by_tot.append({"function": f"{short_name(fname)}:{line}({func})", "ncalls": nc, "tottime_ms": tt * 1e3})
    buf = io.StringIO()
    pstats.Stats(prof, stream=buf).sort_stats("cumulative").print_stats(top)
    return {"calls": calls, "task": task.to_dict(), "total_s": st.total_tt, "top_cumulative": rows,
            "top_tottime": by_tot, "text": buf.getvalue()}
