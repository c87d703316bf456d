"""The compiled kernel and the small-batch paths of ``Workspace.valid`` against the numpy reference.

``Workspace.valid_reference`` (pure numpy, ``feasibility/workspace.py`` + ``feasibility/constraints``)
is the reference implementation. Every other path must give bit-identical answers on random points
and on points on and within 1e-13 .. 1e-5 m of every boundary curve: the compiled kernel
(``torso_planner.workspace.compiled``, skipped without numba), the per-point test for single points and small
batches, ``valid_xz`` (compiled and pure Python), for contiguous, strided, Fortran-ordered, float32
and read-only inputs, on one thread and on the pool.
"""
from __future__ import annotations

import numpy as np
import pytest

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.workspace import compiled, parallel
from torso_planner.workspace.constraints import elbow_arrays, elbow_xz

from test_workspace_speed_paths import boundary_points

needs_numba = pytest.mark.skipif(not compiled.available(), reason="numba is not installed")

TAU = ((-230.0, 230.0), (-230.0, 230.0))


def _cases(rng, k):
    """k random workspaces: loads, asymmetric limits, margins (half with a clearance margin), two torsos."""
    from conftest import _random_case, _random_margins
    unequal = Torso("unequal", 0.35, 0.25, (-2.4, 3.5), (-1.2, 1.4), (0.1, 2.6), (-0.4, 2.2), TAU, (1.0, 1.0, 1.0))
    out = [Workspace(Torso.justin(), Load.lift(10.0), TAU, Margins()),
           Workspace(Torso.justin(), Load.lift(10.0), TAU, Margins.none()),
           Workspace(Torso.justin(), Load(0.0), margins=Margins.none())]
    for i in range(k):
        load, lims = _random_case(rng)
        out.append(Workspace(unequal if i % 3 == 2 else Torso.justin(), load, lims,
                             _random_margins(rng, clearance_m=0.02 if i % 2 else 0.0)))
    return out


def _points(ws, rng, n=20_000):
    pts = np.concatenate([rng.uniform(-0.7, 0.7, (n, 2)), boundary_points(ws, rng, 300),
                          rng.uniform(-50.0, 50.0, (200, 2)), np.zeros((3, 2))])
    return pts[rng.permutation(len(pts))]


@needs_numba
def test_compiled_kernel_equals_the_numpy_reference_on_random_and_boundary_points():
    rng = np.random.default_rng(2024)
    mixed = 0
    for ws in _cases(rng, 24):
        pts = _points(ws, rng)
        ref = ws.valid_reference(pts)
        with compiled.backend("compiled"):
            got = ws.valid(pts)
        bad = np.flatnonzero(got != ref)
        assert bad.size == 0, f"{bad.size} mismatches for {ws!r}, first at {pts[bad[0]].tolist()}"
        mixed += 0.0 < ref.mean() < 1.0
    assert mixed >= 10                                    # many cases have both valid and invalid points


@pytest.mark.parametrize("backend", ["numpy", "auto"])
def test_every_path_and_layout_gives_the_reference(backend):
    rng = np.random.default_rng(7)
    ws = Workspace(Torso.justin(), Load.lift(15.0), TAU, Margins(clearance_margin_m=0.01))
    pts = _points(ws, rng, 5000)
    ref = ws.valid_reference(pts)
    with compiled.backend(backend):
        np.testing.assert_array_equal(ws.valid(pts), ref)
        np.testing.assert_array_equal(ws.valid(np.asfortranarray(pts)), ref)
        wide = np.zeros((len(pts), 4))
        wide[:, 1:3] = pts
        np.testing.assert_array_equal(ws.valid(wide[:, 1:3]), ref)                 # strided view
        np.testing.assert_array_equal(ws.valid(pts[::-1]), ref[::-1])               # negative stride
        ro = pts.copy()
        ro.setflags(write=False)
        np.testing.assert_array_equal(ws.valid(ro), ref)
        f32 = pts.astype(np.float32)
        np.testing.assert_array_equal(ws.valid(f32), ws.valid_reference(f32.astype(float)))
        np.testing.assert_array_equal(ws.valid(pts.tolist()[:40]), ref[:40])       # nested lists
        for k in (0, 1, 2, 3, 15, 16, 17, 100):                                     # small batches
            np.testing.assert_array_equal(ws.valid(pts[:k]), ref[:k])
        for i in range(0, len(pts), 97):                                            # single points
            p = pts[i]
            assert ws.valid(p) is bool(ref[i])
            assert ws.valid(tuple(p.tolist())) is bool(ref[i])
            assert ws.valid_xz(float(p[0]), float(p[1])) is bool(ref[i])
            assert ws.point_test.valid_xz(float(p[0]), float(p[1])) is bool(ref[i])
        with parallel.configure(chunk=301, n_threads=2):                            # chunked, threaded
            np.testing.assert_array_equal(ws.valid(pts), ref)
        with parallel.configure(chunk=301, n_threads=1):
            np.testing.assert_array_equal(ws.valid(pts), ref)


@needs_numba
def test_compiled_valid_xz_equals_pure_python_and_returns_bool():
    rng = np.random.default_rng(5)
    for ws in _cases(rng, 6):
        pts = _points(ws, rng, 2000)
        comp = compiled.point_function(ws.point_test.params_array, ws.point_test.rows_array)
        py = ws.point_test.valid_xz
        for x, z in pts.tolist():
            a, b = comp(x, z), py(x, z)
            assert type(a) is bool and a == b


def test_single_point_input_errors_are_unchanged():
    from torso_planner.errors import InvalidInputError
    ws = Workspace(Torso.justin(), Load.lift(10.0))
    for bad in (np.array([np.nan, 0.3]), np.array([0.1, np.inf]), [0.1, "a"], np.array([True, False]), np.zeros(3)):
        with pytest.raises(InvalidInputError):
            ws.valid(bad)


def test_elbow_numpy_and_scalar_forms_round_identically():
    rng = np.random.default_rng(3)
    for l2, l3 in ((0.3, 0.3), (0.35, 0.25), (0.2, 0.45)):
        pts = np.concatenate([rng.uniform(-1.0, 1.0, (3000, 2)), rng.normal(0.0, 1e-6, (100, 2))])
        a0, l2sq = 0.5 * (l2 * l2 - l3 * l3), l2 * l2
        arr = elbow_arrays(pts[:, 0].copy(), pts[:, 1].copy(), a0, l2sq)
        for i, (x, z) in enumerate(pts.tolist()):
            assert elbow_xz(x, z, a0, l2sq) == tuple(float(v[i]) for v in arr)


def test_backend_switch_and_environment_names():
    with compiled.backend("numpy"):
        assert not compiled.available() and not compiled.loaded()
    from torso_planner.errors import InvalidInputError
    with pytest.raises(InvalidInputError):
        with compiled.backend("fast"):
            pass
    with pytest.raises(InvalidInputError):
        with parallel.configure(chunk=0):
            pass
    assert compiled.BACKEND_ENV == "TORSO_FEASIBILITY_BACKEND"
