"""Start-up of the command line: each command loads only what it uses (``torso check`` of an empty-world
file no compiled kernel, planner or plotting; ``torso lift --no-figures`` no pyplot, MuJoCo or demo),
and what is loaded late behaves as if loaded early (deferred pyplot, the scene kernels, the figures)."""
import io
import os
import subprocess
import sys

import pytest

from torso_planner.cli.main import main


def _run(code: str) -> str:
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


@pytest.fixture(scope="module")
def lift_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("lift")
    assert main(["lift", "--payload-kg", "10", "--object-distance-m", "0.5", "--out", str(out), "--no-figures"]) == 0
    return out


HEAVY = ("numba", "llvmlite", "ompl", "toppra", "scipy", "matplotlib", "mujoco", "dask", "highspy",
         "torso_planner.world.kernel_jit", "torso_planner.plan.tcp_plan", "torso_planner.tasks", "torso_planner.execute")


def test_checking_an_empty_world_file_loads_no_kernel_planner_or_plotting(lift_dir):
    out = _run("import sys\nfrom torso_planner.cli.main import main\n"
               f"rc = main(['check', {str(lift_dir / 'trajectory.csv')!r}])\n"
               f"heavy = [m for m in {HEAVY!r} if m in sys.modules]\n"
               "print('RESULT', rc, heavy)\n")
    assert "VALID" in out and "RESULT 0 []" in out, out[-2000:]


def test_executing_a_file_loads_no_compiled_kernel(lift_dir, tmp_path):
    """``torso execute`` draws its view and computes its metrics on a few thousand points: in numpy
    (``compiled.numpy_unless_loaded``), without loading numba and the workspace kernel."""
    out = _run("import sys\nfrom torso_planner.cli.main import main\n"
               f"rc = main(['execute', {str(lift_dir / 'trajectory.csv')!r}, '--out', {str(tmp_path)!r}])\n"
               "print('RESULT', rc, [m for m in ('numba', 'llvmlite') if m in sys.modules])\n")
    assert "RESULT 0 []" in out, out[-2000:]
    assert (tmp_path / "view.html").is_file() and (tmp_path / "execution.json").is_file()


def test_one_off_batches_give_the_compiled_values():
    """``numpy_unless_loaded`` changes the time taken, not the values: clearance and binding on a grid
    are the same in the numpy path as in the compiled kernel."""
    import numpy as np

    from torso_planner import Load, Margins, Torso, Workspace
    from torso_planner.workspace import compiled

    torso = Torso.justin()
    ws = Workspace(torso, Load.carried(torso, 10.0), torso.tau_limits_nm, Margins())
    gx, gz = np.meshgrid(np.linspace(-0.2, 0.9, 60), np.linspace(-0.3, 1.2, 60))
    grid = np.column_stack([gx.ravel(), gz.ravel()])
    with compiled.backend("compiled"):
        c_fast, b_fast = ws.clearance(grid), ws.binding(grid)
        with compiled.numpy_unless_loaded():        # loaded here: stays compiled
            assert compiled.loaded()
    with compiled.backend("numpy"):
        assert not compiled.loaded()
        c_np, b_np = ws.clearance(grid), ws.binding(grid)
    assert np.array_equal(c_fast, c_np) and (b_fast == b_np).all()
    assert (c_np > 0).any() and (c_np < 0).any()


def test_a_lift_without_figures_defers_pyplot_and_loads_no_demo(tmp_path):
    out = _run("import sys\nfrom torso_planner.cli.main import main\n"
               f"rc = main(['lift', '--payload-kg', '10', '--out', {str(tmp_path)!r}, '--no-figures'])\n"
               "plt = sys.modules.get('matplotlib.pyplot')\n"
               "late = [m for m in ('matplotlib.figure', 'matplotlib.axes', 'mujoco', 'torso_planner.cli.demo', "
               "'torso_planner.execute.simulate', 'torso_planner.view.page') if m in sys.modules]\n"
               "print('RESULT', rc, type(plt).__name__, late)\n")
    assert "RESULT 0 _DeferredModule []" in out, out[-2000:]


def test_a_deferred_pyplot_loads_on_first_use_and_draws_as_usual():
    _run("import sys\nfrom torso_planner.cli.deferred import defer_pyplot\n"
         "defer_pyplot(); defer_pyplot()\n"
         "import matplotlib.pyplot as plt\nimport matplotlib.pyplot as again\n"
         "assert plt is again and type(plt).__name__ == '_DeferredModule' and 'matplotlib.figure' not in sys.modules\n"
         "from torso_planner.plotting import pyplot\n"
         "p = pyplot()\nassert p is plt and type(plt) is type(sys) and 'matplotlib.figure' in sys.modules\n"
         "from matplotlib.pyplot import subplots\nfig, ax = subplots()\nax.plot([0, 1], [1, 0])\n"
         "import matplotlib; assert matplotlib.get_backend().lower() == 'agg'\n"
         "defer_pyplot()\nassert not any(type(f).__name__ == '_DeferPyplot' for f in sys.meta_path)\n")


def test_the_world_kernel_is_bound_on_first_use():
    _run("import sys\nfrom torso_planner.world import kernel\n"
         "assert 'numba' not in sys.modules and 'torso_planner.world.kernel_jit' not in sys.modules\n"
         "f = kernel.clearance_tcp\nfrom torso_planner.world import kernel_jit\n"
         "assert f is kernel_jit.clearance_tcp and kernel.certify_edge is kernel_jit.certify_edge\n"
         "assert 'clearance_joint' in dir(kernel) and 'clearance_joint' in vars(kernel)\n"
         "try:\n    kernel.nonsense\nexcept AttributeError as e:\n    assert 'nonsense' in str(e)\n"
         "else:\n    raise AssertionError('no AttributeError')\n")


def test_a_fixed_tight_layout_writes_the_bytes_of_matplotlibs_own(tmp_path):
    """``save_and_close`` drops the placeholder layout engine (one draw instead of two): same PNG bytes."""
    from torso_planner.plotting import DPI, pyplot, save_and_close

    plt = pyplot()

    def draw():
        fig, axes = plt.subplots(2, 1, figsize=(6, 4), sharex=True)
        for i, ax in enumerate(axes):
            ax.plot(range(50), [(k * (i + 2)) % 7 for k in range(50)], label=f"tau{i + 2}")
            ax.imshow([[0.0, 1.0], [1.0, 0.0]], extent=(0, 10, 0, 5), alpha=0.4)
            ax.set_ylabel(f"tau{i + 2} [N m]")
            ax.legend(loc="lower right", fontsize=8)
        fig.suptitle("a figure")
        return fig

    fig = draw()
    fig.tight_layout()
    ref = io.BytesIO()
    fig.savefig(ref, dpi=DPI, format="png")
    plt.close(fig)
    assert save_and_close(plt, draw(), tmp_path / "fig.png").read_bytes() == ref.getvalue()


def test_the_startup_benchmark_attributes_import_time_by_package():
    from benchmarks.bench_startup import import_figures, parse_importtime
    stderr = "\n".join([
        "import time: self [us] | cumulative | imported package",
        "import time:      1000 |       1000 |   encodings.utf_8",
        "import time:      2000 |       3000 | site",
        "import time:       500 |        500 |     numpy._core",
        "import time:      9000 |       9500 |   numpy",
        "import time:      4000 |      13500 | torso_planner.model.torso",
        "import time:      6000 |       6000 | pinocchio",
    ])
    rows = parse_importtime(stderr)
    assert rows[0] == ("encodings.utf_8", 1.0, 1.0, 1) and rows[-1] == ("pinocchio", 6.0, 6.0, 0)
    f = import_figures(rows, startup={"site"})
    assert f == {"total_ms": 19.5, "own_ms": 4.0, "packages_ms": {"numpy": 9.5, "pinocchio": 6.0}}


def test_the_cli_asks_for_one_blas_thread_unless_told_otherwise(monkeypatch):
    from torso_planner.cli.main import BLAS_THREADS_ENV, single_threaded_blas
    for k in BLAS_THREADS_ENV:
        monkeypatch.delenv(k, raising=False)
    single_threaded_blas()
    assert os.environ["OPENBLAS_NUM_THREADS"] == "1"
    monkeypatch.delenv("OPENBLAS_NUM_THREADS")
    monkeypatch.setenv("OMP_NUM_THREADS", "4")
    single_threaded_blas()
    assert "OPENBLAS_NUM_THREADS" not in os.environ and os.environ["OMP_NUM_THREADS"] == "4"
