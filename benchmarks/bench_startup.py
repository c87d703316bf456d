"""Start-up of the command line: ``torso`` commands timed in fresh processes, and where their imports go.

``python -m benchmarks startup [--repeats 7] [--bytecode compiled|source] [--no-scene] [--out DIR] [--json]``

Writes ``startup.json`` and ``startup.md`` to DIR (default ``out/bench``). Each command runs in a
fresh process (``subprocess``), round after round with the commands interleaved, so that the load
of a shared machine hits them alike; one untimed warm-up round comes first (it writes the files
the checks read and fills numba's on-disk cache). Commands (``COMMANDS``):

- ``baseline``: ``python -c "import torso_planner"`` (interpreter start-up and the package's
  ``__init__``: the floor every command stands on);
- ``floor_check``: ``python -c "import numpy, pinocchio"``: the packages ``torso check`` recomputes the
  torques with (Pinocchio's import loads coal), the floor under ``check`` that no project change moves;
- ``floor_numba``: ``python -c`` calling one trivial kernel loaded from numba's on-disk cache
  (``FLOOR_KERNEL``, written to the scratch directory; the warm-up round fills its cache): numba's import
  and its first-use set-up (its typing and target registries), paid by any process that runs a compiled
  kernel;
- ``help``: ``torso --help``;
- ``check``: ``torso check lift/trajectory.csv`` (the empty-world lift below, its sidecar beside it:
  the dense 1 kHz re-verification, torques recomputed with Pinocchio);
- ``check_scene``: ``torso check scene/trajectory.csv`` (a lift in the in-bin scene: also the
  collision re-check at every sample, numba's kernels loaded from the cache; ``--no-scene`` skips it);
- ``lift_no_figures``: ``torso lift --object-distance-m 0.5 --payload-kg 10 --out DIR --no-figures``;
- ``lift_figures``: the same with its figures (workspace, torques, joints) and ``view.html``;
- ``check_many``: ``torso check`` of ``MANY_FILES`` copies of the lift's file (each with its sidecar) in one
  process, against ``MANY_FILES`` fresh ``check`` processes of the same run (``many_files``: both, their
  ratio and the cost of each further file).

Figures (keys of the JSON): ``commands.NAME.{best_s, median_s, cpu_median_s, over_baseline_s, wall_s}``
(``wall_s``: n, median, p95, min, max of the wall times [s]; ``over_baseline_s``: median less the
baseline's median); ``imports.subpackages.NAME`` (every module of ``torso_planner.NAME`` imported in
one fresh process) and ``imports.commands.NAME`` (the command itself run under ``python -X importtime``:
what it really imports, lazily loaded modules included), each ``{total_ms, own_ms, packages_ms}``:
the import time of everything beyond the interpreter's start-up, the part spent in the project's own
modules, and the self time of every top-level package (numpy, numba, matplotlib, ...; 5 ms and more),
from ``-X importtime`` (whose bookkeeping inflates the figures a little).

``--bytecode compiled`` (default) runs a copy of the package with its bytecode compiled
(``compileall``), as a wheel install has it; ``source`` runs the package where it is imported from,
as it is (with ``PYTHONDONTWRITEBYTECODE`` set nothing is cached, and every start compiles every
module of the project it imports). The verdicts are those of the ``startup`` targets in
``benchmarks.targets`` (median wall times).
"""
from __future__ import annotations

import argparse
import json
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torso_planner

from benchmarks import provenance
from benchmarks.report_files import publish
from benchmarks.stats import summary
from benchmarks.targets import targets_of, verdict_lines, verdicts

PACKAGE = Path(torso_planner.__file__).resolve().parent
"""The package that is timed (copied with ``--bytecode compiled``)."""
SUBPACKAGES = ("model", "workspace", "world", "plan", "retime", "verify", "tasks", "control", "execute", "view",
               "sweep", "cli")
LIFT_ARGS = ("lift", "--object-distance-m", "0.5", "--payload-kg", "10")
SCENE_ARGS = ("lift", "--scene", "in-bin", "--payload-kg", "10", "--time-limit-s", "10", "--no-figures")
MANY_FILES = 12
"""Files of the ``check_many`` command (a CI job that checks a dozen trajectories)."""
COMMANDS = {
    "baseline": ("-c", "import torso_planner"),
    "floor_check": ("-c", "import numpy, pinocchio"),
    "floor_numba": ("-c", "import sys\nsys.path.insert(0, '.')\nimport floor_kernel\nfloor_kernel.plus_one(1)"),
    "help": ("--help",),
    "check": ("check", "{work}/lift/trajectory.csv"),
    "check_scene": ("check", "{work}/scene/trajectory.csv"),
    "lift_no_figures": LIFT_ARGS + ("--out", "{work}/timed-nofig", "--no-figures"),
    "lift_figures": LIFT_ARGS + ("--out", "{work}/timed-fig"),
    "check_many": ("check", *(f"{{work}}/many/{k}/trajectory.csv" for k in range(MANY_FILES))),
}
"""Timed command -> its arguments (``-c ...``: the interpreter's; otherwise ``torso``'s), ``{work}``
the scratch directory."""
WARM_UP = {"lift": LIFT_ARGS + ("--out", "{work}/lift", "--no-figures"), "scene": SCENE_ARGS + ("--out", "{work}/scene",)}
"""The runs that write the files the checks read (the warm-up round, untimed)."""
FLOOR_KERNEL = "import numba\n\n\n@numba.njit(cache=True)\ndef plus_one(x):\n    return x + 1\n"
"""``floor_kernel.py`` of the ``floor_numba`` command: one trivial cached kernel."""
MIN_PACKAGE_MS = 5.0
"""Top-level packages with less import self time than this [ms] are not listed."""


def _args(argv):
    p = argparse.ArgumentParser(prog="python -m benchmarks startup", description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=7, help="timed rounds (7)")
    p.add_argument("--bytecode", choices=("compiled", "source"), default="compiled",
                   help="compiled: a copy of the package with compiled bytecode (a wheel install; default); "
                        "source: the package where it is imported from, as it is")
    p.add_argument("--no-scene", action="store_true", help="skip the scene lift and its check (check_scene)")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    p.add_argument("--out", default="out/bench", help="directory of startup.json and startup.md (out/bench)")
    return p.parse_args(argv)


# ---------------------------------------------------------------------------------------------- processes
class Runner:
    """Runs the interpreter or ``torso`` in fresh processes with the package of ``root`` first on the path."""

    def __init__(self, root: Path | None):
        self.env = dict(os.environ)
        if root is not None:
            self.env["PYTHONPATH"] = os.pathsep.join([str(root)] + [p for p in [self.env.get("PYTHONPATH")] if p])
        script = Path(sys.executable).parent / "torso"
        self.torso = [str(script)] if script.is_file() else [sys.executable, "-m", "torso_planner.cli"]

    def argv(self, args, work: Path, python_flags=()) -> list[str]:
        args = [a.format(work=work) for a in args]
        if args[0] == "-c":
            return [sys.executable, *python_flags, *args]
        if python_flags:        # the console script cannot take interpreter flags: run the same entry point
            return [sys.executable, *python_flags, "-m", "torso_planner.cli", *args]
        return [*self.torso, *args]

    def run(self, args, work: Path, python_flags=(), check: bool = True) -> tuple[float, float, subprocess.CompletedProcess]:
        """(wall [s], CPU [s] of the child, the completed process) of one fresh process."""
        argv = self.argv(args, work, python_flags)
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.run(argv, cwd=work, env=self.env, capture_output=True, text=True, timeout=600)
        wall = time.perf_counter() - t0
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        if check and proc.returncode != 0:
            raise SystemExit(f"bench_startup: {' '.join(argv)} exited {proc.returncode}:\n{proc.stderr[-2000:]}")
        return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime), proc

    def package_file(self, work: Path) -> str:
        return self.run(("-c", "import torso_planner; print(torso_planner.__file__)"), work)[2].stdout.strip()


def compiled_copy(dest: Path) -> Path:
    """A copy of ``PACKAGE`` (sources and data, no caches) under ``dest`` with its bytecode compiled."""
    shutil.copytree(PACKAGE, dest / "torso_planner", ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(dest / "torso_planner")], check=True,
                   capture_output=True)
    return dest


# ---------------------------------------------------------------------------------------------- imports
_LINE = re.compile(r"import time:\s+(\d+) \|\s+(\d+) \|( *)(\S+)")


def parse_importtime(stderr: str) -> list[tuple[str, float, float, int]]:
    """(module, self [ms], cumulative [ms], depth) of every line of ``-X importtime`` output, in its order."""
    out = []
    for line in stderr.splitlines():
        m = _LINE.match(line)
        if m:
            out.append((m.group(4), int(m.group(1)) / 1e3, int(m.group(2)) / 1e3, len(m.group(3)) // 2))
    return out


def import_figures(rows, startup: set[str]) -> dict:
    """``{total_ms, own_ms, packages_ms}`` of importtime rows, leaving out the interpreter's start-up
    imports (``startup``: the top-level modules ``python -c pass`` imports)."""
    total = sum(cum for name, _, cum, depth in rows if depth == 0 and name not in startup)
    skip_depth = None
    packages: dict[str, float] = {}
    own = 0.0
    for name, self_ms, _, depth in reversed(rows):     # parents come after their children: walk from the top
        if skip_depth is not None and depth > skip_depth:
            continue
        skip_depth = depth if depth == 0 and name in startup else None
        if skip_depth is not None:
            continue
        top = name.split(".")[0]
        if top == "torso_planner":
            own += self_ms
        else:
            packages[top] = packages.get(top, 0.0) + self_ms
    listed = {k: round(v, 1) for k, v in sorted(packages.items(), key=lambda kv: -kv[1]) if v >= MIN_PACKAGE_MS}
    return {"total_ms": round(total, 1), "own_ms": round(own, 1), "packages_ms": listed}


def _modules(root: Path, sub: str) -> list[str]:
    base = root / "torso_planner" / sub
    names = []
    for p in sorted(base.rglob("*.py")):
        if p.name == "__main__.py" or "__pycache__" in p.parts:
            continue
        rel = p.relative_to(root).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        names.append(".".join(parts))
    return names


def subpackage_imports(runner: Runner, root: Path, work: Path, startup: set[str]) -> dict:
    """``import_figures`` of every subpackage: all of its modules imported in one fresh process."""
    out = {}
    for sub in SUBPACKAGES:
        mods = _modules(root, sub)
        code = ("import importlib\nfor m in " + repr(mods) + ":\n    try:\n        importlib.import_module(m)\n"
                "    except Exception:\n        pass\n")
        proc = runner.run(("-c", code), work, python_flags=("-X", "importtime"))[2]
        out[sub] = dict(import_figures(parse_importtime(proc.stderr), startup), modules=len(mods))
    return out


def command_imports(runner: Runner, names, work: Path, startup: set[str]) -> dict:
    """``import_figures`` of each timed command, run once under ``-X importtime``."""
    out = {}
    for name in names:
        if name == "baseline":
            continue
        proc = runner.run(COMMANDS[name], work, python_flags=("-X", "importtime"))[2]
        out[name] = import_figures(parse_importtime(proc.stderr), startup)
    return out


# ---------------------------------------------------------------------------------------------- the run
def _timings(walls: list[float], cpus: list[float]) -> dict:
    return {"best_s": round(min(walls), 4), "median_s": round(statistics.median(walls), 4),
            "cpu_median_s": round(statistics.median(cpus), 4), "wall_s": summary(walls)}


def run(repeats: int = 7, bytecode: str = "compiled", scene: bool = True) -> dict:
    names = [n for n in COMMANDS if scene or n != "check_scene"]
    load0 = provenance.loadavg()
    with tempfile.TemporaryDirectory(prefix="bench_startup_") as tmp:
        tmp = Path(tmp)
        work = tmp / "work"
        work.mkdir()
        root = compiled_copy(tmp / "copy") if bytecode == "compiled" else None
        runner = Runner(root)
        imported_from = runner.package_file(work)
        if root is not None and not imported_from.startswith(str(root)):
            raise SystemExit(f"bench_startup: the copy in {root} is not imported first ({imported_from})")
        for key, args in WARM_UP.items():
            if scene or key != "scene":
                runner.run(args, work)
        (work / "floor_kernel.py").write_text(FLOOR_KERNEL)
        for k in range(MANY_FILES):                         # the files of check_many: copies of the lift's
            shutil.copytree(work / "lift", work / "many" / str(k))
        for name in names:                                  # warm-up round: caches, the OS's file cache
            runner.run(COMMANDS[name], work)
        walls: dict = {n: [] for n in names}
        cpus: dict = {n: [] for n in names}
        for _ in range(max(1, int(repeats))):
            for name in names:
                w, c, _ = runner.run(COMMANDS[name], work)
                walls[name].append(w)
                cpus[name].append(c)
        startup = {n for n, _, _, d in parse_importtime(runner.run(("-c", "pass"), work, ("-X", "importtime"))[2].stderr)
                   if d == 0}
        imports = {"subpackages": subpackage_imports(runner, root or PACKAGE.parent, work, startup),
                   "commands": command_imports(runner, names, work, startup)}
    commands = {n: _timings(walls[n], cpus[n]) for n in names}
    base = commands["baseline"]["median_s"]
    for n in names:
        commands[n]["over_baseline_s"] = round(commands[n]["median_s"] - base, 4)
    one, many = commands["check"]["median_s"], commands["check_many"]["median_s"]
    many_files = {"files": MANY_FILES, "one_process_s": many, "processes_s": round(MANY_FILES * one, 4),
                  "ratio": round(MANY_FILES * one / many, 2), "per_further_file_s": round((many - one) / (MANY_FILES - 1), 4)}
    out = {"repeats": max(1, int(repeats)), "bytecode": bytecode, "imported_from": imported_from,
           "dont_write_bytecode": bool(os.environ.get("PYTHONDONTWRITEBYTECODE")),
           "commands": commands, "many_files": many_files, "imports": imports,
           "loadavg_start": load0, "loadavg_end": provenance.loadavg(), "machine": provenance.machine(),
           "versions": provenance.versions(), "git": provenance.git_state()}
    out["targets"] = verdicts("startup", out)
    return out


LABELS = {"baseline": 'python -c "import torso_planner"', "floor_check": 'python -c "import numpy, pinocchio"',
          "floor_numba": "python -c: one cached numba kernel", "help": "torso --help", "check": "torso check (empty world)",
          "check_scene": "torso check (in-bin scene)", "lift_no_figures": "torso lift --no-figures",
          "lift_figures": "torso lift (figures, view.html)",
          "check_many": f"torso check of {MANY_FILES} files in one process"}


def markdown(r: dict) -> str:
    m = r["machine"]
    lines = ["# Start-up of the command line", "",
             f"{r['repeats']} rounds of fresh processes, commands interleaved; bytecode: {r['bytecode']}; "
             f"{m['cpu_count']} CPUs, load average {r['loadavg_start'][0]:.2f} -> {r['loadavg_end'][0]:.2f} "
             "(a shared machine: compare within the run).", "",
             "| command | best [s] | median [s] | CPU median [s] | median - baseline [s] |",
             "| --- | ---: | ---: | ---: | ---: |"]
    for n, c in r["commands"].items():
        lines.append(f"| {LABELS[n]} | {c['best_s']:.3f} | {c['median_s']:.3f} | {c['cpu_median_s']:.3f} | "
                     f"{c['over_baseline_s']:.3f} |")
    mf = r["many_files"]
    lines += ["", f"`torso check` of {mf['files']} files: {mf['one_process_s']:.2f} s in one process, against "
              f"{mf['processes_s']:.2f} s in {mf['files']} fresh processes ({mf['files']} x the median of one; "
              f"x{mf['ratio']:.1f}); each further file {mf['per_further_file_s']:.3f} s."]
    c = r["commands"]
    lines += ["", f"Floors of the same run (medians): `import numpy, pinocchio` {c['floor_check']['median_s']:.3f} s, "
              f"under `torso check` ({c['check']['median_s']:.3f} s); numba's import and first use "
              f"{c['floor_numba']['median_s']:.3f} s, under every command that runs a compiled kernel (the lifts, a "
              "check in a scene)."]
    lines += ["", "Import time of each command (`-X importtime`, beyond the interpreter's start-up) and of every "
              "subpackage (all of its modules), with the self time of the packages it loads [ms]:", "",
              "| imported by | total | torso_planner | packages (self time) |", "| --- | ---: | ---: | --- |"]
    for group, label in (("commands", "command"), ("subpackages", "torso_planner.")):
        for n, f in r["imports"][group].items():
            pk = ", ".join(f"{k} {v:.0f}" for k, v in list(f["packages_ms"].items())[:6])
            who = LABELS.get(n, n) if group == "commands" else f"{label}{n}"
            lines.append(f"| {who} | {f['total_ms']:.0f} | {f['own_ms']:.0f} | {pk} |")
    lines += [""] + verdict_lines("startup", r)
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    a = _args(list(sys.argv[1:] if argv is None else argv))
    if not targets_of("startup"):
        print("bench_startup: no startup targets registered in benchmarks.targets", file=sys.stderr)
    r = run(a.repeats, a.bytecode, scene=not a.no_scene)
    publish(a.out, "startup", r, markdown(r))
    if a.json:
        print(json.dumps(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
