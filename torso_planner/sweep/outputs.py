"""The files of a sweep's output directory, and how they are made from its store.

Layout of ``out_dir``: ``runs.jsonl`` (``SweepStore``, every finished run), ``runs.csv`` (the tidy
table), ``OMPL_DIR/*.log`` (OMPL benchmark logs, one per experiment), ``DB_NAME`` (the logs
converted by OMPL's ``ompl_benchmark_statistics``), ``FIGURES_DIR/*.png``, ``SPEC_NAME`` (the
spec that ran), ``SUMMARY_NAME`` (the session's summary), ``WORKER_LOG`` (the worker children's
stderr) and the directory lock (``sweep_lock``). Every file but the store and the worker log is
rewritten whole, atomically, from the store at the end of each session (partial or not).
"""
from __future__ import annotations

from pathlib import Path
from torso_planner.sweep.ompl_log import to_database, write_logs
from torso_planner.sweep.plots import plot_all

OMPL_DIR = "ompl"
DB_NAME = "sweep.db"
FIGURES_DIR = "figures"
SPEC_NAME = "spec.json"
SUMMARY_NAME = "summary.json"
WORKER_LOG = "workers.log"


def success_by_payload(records) -> dict:
    """``{payload "g" [kg]: (successes, runs)}`` in the order the payloads first appear."""
    out: dict = {}
    for r in records:
        k = f"{float(r['payload_kg']):g}"
        ok, n = out.get(k, (0, 0))
        out[k] = (ok + bool(r["success"]), n + 1)
    return out


def executed_by_payload(records) -> dict:
    """``{payload "g" [kg]: {"inside": (executed ok, planned ok), "outside": (...)}}``: of the lifts that
    were planned (``success``) and carry an execution (``executed_ok`` true or false), how many executed
    within tolerance, split by whether the drawn actual payload was inside the tolerance; {} for a
    sweep that did not execute."""
    out: dict = {}
    for r in records:
        if not isinstance(r.get("executed_ok"), bool):
            continue
        cell = out.setdefault(f"{float(r['payload_kg']):g}", {"inside": (0, 0), "outside": (0, 0)})
        if not r["success"]:
            continue
        side = "inside" if r.get("payload_error_inside") is True else "outside"
        ok, n = cell[side]
        cell[side] = (ok + r["executed_ok"], n + 1)
    return out


def write_outputs(spec, runs, store, out_dir: Path, *, logs: bool = True, db: bool = True, plots: bool = True) -> dict:
    """Table, OMPL logs (+ database) and figures from what is in the store; returns {name: path}.

    Args:
        spec: the ``SweepSpec`` (experiment properties of the logs).
        runs: its runs (the table's order; records of other specs are left out).
        store: the ``SweepStore``.
        out_dir: the output directory.
        logs, db, plots: write the OMPL logs, convert them to ``DB_NAME``, draw the figures.
    """
    out_dir = Path(out_dir)
    files = {"jsonl": str(store.path), "csv": str(store.write_csv(runs))}
    records = store.records(runs)
    if logs and records:
        for old in (out_dir / OMPL_DIR).glob("*.log"):   # logs of an earlier spec must not be converted with these
            old.unlink()
        paths = write_logs(spec, records, out_dir / OMPL_DIR)
        files["ompl_logs"] = str(out_dir / OMPL_DIR)
        if db:
            files["db"] = str(to_database(paths, out_dir / DB_NAME))
    if plots and records:
        files.update({k: str(v) for k, v in plot_all(records, out_dir / FIGURES_DIR).items()})
    return files
