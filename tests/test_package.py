"""The package's shape: one import package laid out by stage, each stage importing only earlier ones,
the user's names importable from the top (each defined once), and a cheap ``import torso_planner``."""
import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

import torso_planner

ROOT = Path(torso_planner.__file__).resolve().parent
FOUNDATION = ("errors", "status", "validate", "files", "toml_text", "plotting", "numba_cache", "lazy")
STAGES = ("model", "workspace", "world", "plan", "retime", "verify", "tasks", "control", "execute", "view", "sweep",
          "cli")
"""Data-flow order: a stage may import the foundation, itself and the stages before it."""


def _rank(module: str) -> int:
    parts = module.split(".")
    if len(parts) < 2 or parts[1] in FOUNDATION or parts[1] == "__init__":
        return -1
    return STAGES.index(parts[1])


def _modules():
    for p in sorted(ROOT.rglob("*.py")):
        rel = p.relative_to(ROOT.parent).with_suffix("")
        name = ".".join(rel.parts)
        yield (name[:-len(".__init__")] if name.endswith(".__init__") else name), p


def _project_imports(name: str, path: Path):
    """(line, imported module, inside a function) of every import of the package in a module."""
    tree = ast.parse(path.read_text())
    inner = {id(n) for f in ast.walk(tree) if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef))
             for n in ast.walk(f) if n is not f}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                pkg = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
                base = ".".join(pkg[:len(pkg) - node.level + 1] + ([node.module] if node.module else []))
            mods = [base]
        elif isinstance(node, ast.Import):
            mods = [a.name for a in node.names]
        else:
            continue
        for m in mods:
            if m.split(".")[0] == "torso_planner":
                yield node.lineno, m, id(node) in inner


def test_every_stage_imports_only_earlier_stages_at_module_level():
    upward, local = [], []
    for name, path in _modules():
        if name == "torso_planner":
            continue
        for line, m, inside in _project_imports(name, path):
            if inside:
                local.append(f"{path.name}:{line} imports {m} inside a function")
            elif m != "torso_planner" and _rank(m) > _rank(name):
                upward.append(f"{name}:{line} imports the later stage {m}")
    assert not upward, "\n".join(upward)
    assert not local, "\n".join(local)


def test_the_top_level_names_are_defined_once_in_their_stage():
    for name in torso_planner.__all__:
        obj = getattr(torso_planner, name)
        module, _, attr = torso_planner._EXPORTS[name].partition(":")
        assert getattr(importlib.import_module(module), attr or name) is obj
        if hasattr(obj, "__module__") and callable(obj):
            assert obj.__module__ == module, f"{name} is defined in {obj.__module__}, exported from {module}"
    with pytest.raises(AttributeError, match="no attribute 'nonsense'"):
        torso_planner.nonsense


def test_importing_the_package_loads_no_heavy_dependency():
    code = ("import sys, torso_planner; torso_planner.Torso; torso_planner.Workspace; "
            "heavy = [m for m in ('ompl', 'toppra', 'mujoco', 'matplotlib', 'pinocchio', 'dask') if m in sys.modules]; "
            "assert not heavy, heavy")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_the_cli_imports_only_the_command_it_runs():
    code = ("import sys; from torso_planner.cli.main import build_parser; build_parser(['check', 'x.csv']); "
            "assert 'torso_planner.cli.check' in sys.modules; "
            "others = [m for m in ('torso_planner.cli.lift', 'torso_planner.cli.execute', 'mujoco') "
            "if m in sys.modules]; assert not others, others")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_the_check_loads_no_compiled_kernel_planner_or_plotting():
    """``torso check`` of a file without a scene needs Pinocchio, not numba's kernels (loaded on the
    first scene check), OMPL, TOPP-RA or matplotlib (tests/test_startup.py runs the command itself)."""
    code = ("import sys, torso_planner.verify.check, torso_planner.cli.check, torso_planner.world.kernel; "
            "heavy = [m for m in ('numba', 'ompl', 'toppra', 'scipy', 'matplotlib', 'mujoco', 'dask', "
            "'torso_planner.world.kernel_jit', 'torso_planner.plan.tcp_plan') if m in sys.modules]; "
            "assert not heavy, heavy")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_lift_imports_neither_the_demo_nor_the_view():
    code = ("import sys; from torso_planner.cli.main import build_parser; build_parser(['lift']); "
            "others = [m for m in ('torso_planner.cli.demo', 'torso_planner.execute', 'torso_planner.view.page', "
            "'mujoco') if m in sys.modules]; assert not others, others")
    subprocess.run([sys.executable, "-c", code], check=True)
