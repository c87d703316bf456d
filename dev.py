#!/usr/bin/env python3
"""One-command set-up and tasks, needing only Python 3.11 and pip.

    python3 dev.py demo     # create .venv, install the project, run the lift-from-floor demo -> out/demo/
    python3 dev.py test     # create .venv, install the project with its dev extra, run the fast test tier
    python3 dev.py test --slow    # the slow end-to-end tier (CI runs both); --all: every test
    python3 dev.py bench [NAME]   # the performance benchmarks (default: all) -> out/bench/
"""
from __future__ import annotations

import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
PY = VENV / ("Scripts/python.exe" if os.name == "nt" else "bin/python")
BIN = PY.parent


def ensure_env(extras: str = "dev") -> None:
    stamp = VENV / f".installed-{extras}"
    pyproject = ROOT / "pyproject.toml"
    if not PY.exists():
        print(f"creating {VENV}", flush=True)
        venv.EnvBuilder(with_pip=True).create(VENV)
    if not stamp.exists() or stamp.stat().st_mtime < pyproject.stat().st_mtime:
        subprocess.check_call([str(PY), "-m", "pip", "install", "-q", "--upgrade", "pip"])
        subprocess.check_call([str(PY), "-m", "pip", "install", "-q", "-e", f".[{extras}]"], cwd=ROOT)
        stamp.touch()


def run(cmd: list[str]) -> int:
    print("+", " ".join(cmd), flush=True)
    return subprocess.call(cmd, cwd=ROOT)


def main(argv: list[str]) -> int:
    task = argv[1] if len(argv) > 1 else "help"
    rest = argv[2:]
    if task == "demo":
        ensure_env()
        return run([str(BIN / "torso"), "demo", "--out", "out/demo", *rest])
    if task == "test":
        ensure_env()
        tier = ["-m", "not slow"]
        if "--slow" in rest or "--all" in rest:
            tier = ["-m", "slow"] if "--slow" in rest else []
            rest = [a for a in rest if a not in ("--slow", "--all")]
        workers = ["-n", "auto"] if "-n" not in rest else []       # pytest-xdist: one worker per core
        return run([str(PY), "-m", "pytest", *workers, *tier, *rest])
    if task == "bench":
        ensure_env()
        return run([str(PY), "-m", "benchmarks", *(rest or ["all"]), "--out", "out/bench"])
    print(__doc__)
    return 0 if task == "help" else 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
